// Stand-in (see CoreMinimal.h): the editor's import factory base class.
#pragma once
#include "CoreMinimal.h"
class FFeedbackContext {};
class UFactory : public UObject {
  public:
    UClass *SupportedClass = nullptr;
    TArray<FString> Formats;
    bool bCreateNew = false;
    bool bEditorImport = false;
    bool bText = false;
    virtual UObject *FactoryCreateBinary(UClass *, UObject *, FName, EObjectFlags, UObject *, const TCHAR *, const uint8 *&, const uint8 *, FFeedbackContext *) { return nullptr; }
};
