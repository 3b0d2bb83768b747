// Stand-in (see CoreMinimal.h): the procedural mesh component's calls the plugin makes.
#pragma once
#include "CoreMinimal.h"
#include "Materials/MaterialInterface.h"

struct FProcMeshTangent {
    FVector TangentX;
    bool bFlipTangentY = false;
    FProcMeshTangent() = default;
    FProcMeshTangent(const FVector &x, bool flip) : TangentX(x), bFlipTangentY(flip) {}
};
enum ELevelTick { LEVELTICK_All };
struct FActorComponentTickFunction {};
struct FComponentTick {
    bool bCanEverTick = false;
};

class UActorComponent : public UObject {
  public:
    FComponentTick PrimaryComponentTick;
    virtual void BeginPlay() {}
    virtual void OnRegister() {}
    virtual void TickComponent(float, ELevelTick, FActorComponentTickFunction *) {}
    bool bTickInEditor = false;
};
class USceneComponent : public UActorComponent {
  public:
    const FTransform &GetComponentTransform() const { static FTransform t; return t; }
    virtual FBoxSphereBounds CalcBounds(const FTransform &) const { return FBoxSphereBounds(); }
    void UpdateBounds() {}
};
class UPrimitiveComponent : public USceneComponent {
  public:
    virtual void SetMaterial(int32, UMaterialInterface *) {}
};
class UProceduralMeshComponent : public UPrimitiveComponent {
  public:
    void CreateMeshSection_LinearColor(int32, const TArray<FVector> &, const TArray<int32> &, const TArray<FVector> &, const TArray<FVector2D> &,
                                       const TArray<FLinearColor> &, const TArray<FProcMeshTangent> &, bool) {}
    void UpdateMeshSection_LinearColor(int32, const TArray<FVector> &, const TArray<FVector> &, const TArray<FVector2D> &, const TArray<FLinearColor> &,
                                       const TArray<FProcMeshTangent> &) {}
    void ClearAllMeshSections() {}
};
