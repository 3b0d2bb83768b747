// A quaver portrait (.qvp) as an asset: imported by the QuaverEditor module's factory,
// saved in the project and cooked with it for every platform (no loose files to stage).
#pragma once

#include "CoreMinimal.h"
#include "Engine/DataAsset.h"

#include "QuaverPortrait.generated.h"

UCLASS(BlueprintType)
class QUAVER_API UQuaverPortrait : public UDataAsset
{
    GENERATED_BODY()

public:
    /// The portrait's bytes as imported (validated on import, and again when played).
    UPROPERTY()
    TArray<uint8> Bytes;

    /// The file it was imported from.
    UPROPERTY(VisibleAnywhere, Category = "Quaver")
    FString SourceFile;
};
