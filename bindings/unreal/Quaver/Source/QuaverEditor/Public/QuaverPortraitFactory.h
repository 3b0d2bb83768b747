// Imports a .qvp file as a UQuaverPortrait asset (drag it into the Content Browser):
// validated by the player on import, so a damaged file is refused with its status.
#pragma once

#include "CoreMinimal.h"
#include "Factories/Factory.h"

#include "QuaverPortraitFactory.generated.h"

UCLASS()
class QUAVEREDITOR_API UQuaverPortraitFactory : public UFactory
{
    GENERATED_BODY()

public:
    UQuaverPortraitFactory();

    virtual UObject* FactoryCreateBinary(UClass* Class, UObject* Parent, FName Name, EObjectFlags Flags, UObject* Context, const TCHAR* Type,
                                         const uint8*& Buffer, const uint8* BufferEnd, FFeedbackContext* Warn) override;
};
