// A procedural mesh driven by a quaver portrait: the artist's mesh rebuilt from the
// portrait (one section per primitive, with its UVs and a material slot per material),
// excited from Blueprints or C++ by name or by a contact (point and impulse), and every
// tick advanced, with positions, normals and tangents that hold at large rotations,
// bounds and (when baked) ambient occlusion as vertex colours.
#pragma once

#include "CoreMinimal.h"
#include "Materials/MaterialInterface.h"
#include "ProceduralMeshComponent.h"

#include <array>
#include <vector>

#include "quaver.hpp"

#include "QuaverPortrait.h"

#include "QuaverComponent.generated.h"

UCLASS(ClassGroup = (Physics), meta = (BlueprintSpawnableComponent))
class QUAVER_API UQuaverComponent : public UProceduralMeshComponent
{
    GENERATED_BODY()

public:
    UQuaverComponent();

    /// The portrait to play (import a .qvp into the Content Browser).
    UPROPERTY(EditAnywhere, BlueprintReadOnly, Category = "Quaver")
    TObjectPtr<UQuaverPortrait> Portrait;

    /// One material per material of the portrait's asset, in its order (MaterialNames);
    /// a section without one keeps the engine's default.
    UPROPERTY(EditAnywhere, BlueprintReadOnly, Category = "Quaver")
    TArray<TObjectPtr<UMaterialInterface>> Materials;

    /// The portrait's material names, in order (filled on play).
    UPROPERTY(VisibleAnywhere, BlueprintReadOnly, Category = "Quaver")
    TArray<FString> MaterialNames;

    /// Unreal units per portrait metre: 100 (centimetres).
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
    /// One primitive of the asset: a mesh section over its vertex range.
    struct FSection
    {
        uint32 FirstVertex = 0;
        uint32 VertexCount = 0;
        TArray<FVector> Vertices, Normals;
        TArray<FVector2D> UV0;
        TArray<FLinearColor> Colors;
        TArray<FProcMeshTangent> Tangents;
    };

    FVector ToUnreal(const float* P) const;
    FVector ToUnrealDirection(const float* P) const;
    /// ToUnrealDirection undone: an Unreal vector back in the portrait's frame.
    std::array<float, 3> ToPortraitDirection(const FVector& U) const;
    /// This frame's positions, normals, tangents and AO into every section.
    void Fill();

    TArray<uint8, TAlignedHeapAllocator<QV_PORTRAIT_ALIGNMENT>> Bytes;
    quaver::portrait View;
    quaver::player Player;
    std::vector<FSection> Sections;
    std::vector<float> Positions, Normals, Tangents, Occlusion, RestColors;
    /// The portrait's up axis (+Z for portraits from before format 1.9).
    std::array<float, 3> Up{0.f, 0.f, 1.f};
    bool bRing = false;
    FBox Box;
    bool bReady = false;
};
