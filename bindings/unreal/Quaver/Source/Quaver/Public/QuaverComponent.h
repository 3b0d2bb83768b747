// A procedural mesh driven by a quaver portrait: excite it from Blueprints or C++, and
// every tick it advances and applies positions, normals, bounds and (when baked)
// ambient occlusion as vertex colours.
#pragma once

#include "CoreMinimal.h"
#include "ProceduralMeshComponent.h"

#include <array>
#include <vector>

#include "quaver.hpp"

#include "QuaverComponent.generated.h"

UCLASS(ClassGroup = (Physics), meta = (BlueprintSpawnableComponent))
class QUAVER_API UQuaverComponent : public UProceduralMeshComponent
{
    GENERATED_BODY()

public:
    UQuaverComponent();

    /// Portrait file relative to the project's Content directory (staged as a
    /// non-asset file: Project Settings → Packaging → Additional Non-Asset Directories).
    UPROPERTY(EditAnywhere, BlueprintReadOnly, Category = "Quaver")
    FString PortraitFile = TEXT("Quaver/demo.qvp");

    /// Portrait units per Unreal unit: 100 for portraits baked in metres.
    UPROPERTY(EditAnywhere, BlueprintReadOnly, Category = "Quaver")
    float UnitsPerMetre = 100.f;

    /// Excitation names in palette order.
    UPROPERTY(BlueprintReadOnly, Category = "Quaver")
    TArray<FString> Palette;

    /// Strength scales the designed impulse (1: as baked); between the baked strengths
    /// the responses are blended, outside their range clamped.
    UFUNCTION(BlueprintCallable, Category = "Quaver")
    bool Excite(const FString& Name, float Strength = 1.0f);

    UFUNCTION(BlueprintCallable, Category = "Quaver")
    bool ExciteIndex(int32 Index, float Strength = 1.0f);

    /// A hit between excitations A and B (same force): the impulse (1 - Weight) x A's +
    /// Weight x B's, e.g. a kick from between two baked directions; Weight clamps to [0, 1].
    UFUNCTION(BlueprintCallable, Category = "Quaver")
    bool ExciteBetween(const FString& A, const FString& B, float Weight);

    /// A contact from the game's physics, world space (a hit's impact point and impulse,
    /// kg·cm/s as Unreal's physics gives it): plays the excitation that lands there along
    /// that direction, at the strength of the impulse along it, or a mix of two. False, and
    /// nothing changes, when no excitation reaches the point that way.
    UFUNCTION(BlueprintCallable, Category = "Quaver")
    bool Hit(FVector WorldPoint, FVector WorldImpulse);

protected:
    virtual void BeginPlay() override;
    virtual void TickComponent(float DeltaTime, ELevelTick TickType, FActorComponentTickFunction* ThisTickFunction) override;
    virtual FBoxSphereBounds CalcBounds(const FTransform& LocalToWorld) const override;

private:
    FVector ToUnreal(const float* P) const;
    FVector ToUnrealDirection(const float* P) const;
    /// ToUnrealDirection undone: an Unreal vector back in the portrait's frame.
    std::array<float, 3> ToPortraitDirection(const FVector& U) const;

    /// The portrait's up axis (+Z for portraits from before format 1.9).
    std::array<float, 3> Up{0.f, 0.f, 1.f};

    TArray<uint8, TAlignedHeapAllocator<QV_PORTRAIT_ALIGNMENT>> Bytes;
    quaver::portrait Portrait;
    quaver::player Player;
    std::vector<float> Positions, Normals, Occlusion;
    TArray<FVector> Vertices, VertexNormals;
    // Ambient occlusion as grey vertex colours, when the portrait stores transfer.
    TArray<FColor> VertexColors;
    FBox Box = FBox(ForceInit);
    bool bReady = false;
};
