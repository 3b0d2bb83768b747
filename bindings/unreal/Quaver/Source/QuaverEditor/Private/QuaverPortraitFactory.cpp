#include "QuaverPortraitFactory.h"

#include <vector>

#include "QuaverPortrait.h"
#include "quaver.hpp"

UQuaverPortraitFactory::UQuaverPortraitFactory()
{
    SupportedClass = UQuaverPortrait::StaticClass();
    Formats.Add(TEXT("qvp;quaver portrait"));
    bCreateNew = false;
    bEditorImport = true;
    bText = false;
}

UObject* UQuaverPortraitFactory::FactoryCreateBinary(UClass* Class, UObject* Parent, FName Name, EObjectFlags Flags, UObject* Context, const TCHAR* Type,
                                                     const uint8*& Buffer, const uint8* BufferEnd, FFeedbackContext* Warn)
{
    const size_t Size = size_t(BufferEnd - Buffer);
    // The player reads portraits in place from 16-byte aligned memory.
    struct alignas(QV_PORTRAIT_ALIGNMENT) Block
    {
        uint8 Bytes[QV_PORTRAIT_ALIGNMENT];
    };
    std::vector<Block> Aligned((Size + sizeof(Block) - 1) / sizeof(Block));
    std::memcpy(Aligned.data(), Buffer, Size);
    auto Opened = quaver::portrait::open(Aligned.data(), Size);
    if (!Opened)
    {
        UE_LOG(LogTemp, Error, TEXT("quaver: not a playable portrait: %s"), UTF8_TO_TCHAR(quaver::describe(Opened.code())));
        return nullptr;
    }
    UQuaverPortrait* Asset = NewObject<UQuaverPortrait>(Parent, Class, Name, Flags | RF_Transactional);
    if (!Asset) return nullptr;
    Asset->Bytes.Reset();
    Asset->Bytes.Append(Buffer, int32(Size));
    Buffer = BufferEnd;
    return Asset;
}
