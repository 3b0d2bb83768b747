#include "QuaverComponent.h"

#include "Misc/FileHelper.h"
#include "Misc/Paths.h"

UQuaverComponent::UQuaverComponent()
{
    PrimaryComponentTick.bCanEverTick = true;
}

// Portraits are right-handed in metres with their own up (qv_portrait_up_axis);
// Unreal is left-handed Z-up in centimetres: turn the portrait's up onto +Y (as the
// glTF export does), take glTF's (x, y, z) to Unreal's (x, z, y) (a mirror), scale, and
// reverse each triangle's winding (below).
FVector UQuaverComponent::ToUnreal(const float* P) const
{
    return ToUnrealDirection(P) * UnitsPerMetre;
}

FVector UQuaverComponent::ToUnrealDirection(const float* P) const
{
    const float X = P[0], Y = P[1], Z = P[2];
    FVector YUp;
    if (Up[1] > 0.5f) YUp = FVector(X, Y, Z);
    else if (Up[1] < -0.5f) YUp = FVector(X, -Y, -Z);
    else if (Up[2] > 0.5f) YUp = FVector(X, Z, -Y);
    else if (Up[2] < -0.5f) YUp = FVector(X, -Z, Y);
    else if (Up[0] > 0.5f) YUp = FVector(-Y, X, Z);
    else YUp = FVector(Y, -X, Z);
    return FVector(YUp.X, YUp.Z, YUp.Y);
}

std::array<float, 3> UQuaverComponent::ToPortraitDirection(const FVector& U) const
{
    // Unreal's (x, y, z) is glTF's (x, z, y); then the turn onto +Y undone.
    const float X = U.X, Y = U.Z, Z = U.Y;
    if (Up[1] > 0.5f) return {X, Y, Z};
    if (Up[1] < -0.5f) return {X, -Y, -Z};
    if (Up[2] > 0.5f) return {X, -Z, Y};
    if (Up[2] < -0.5f) return {X, Z, -Y};
    if (Up[0] > 0.5f) return {Y, -X, Z};
    return {-Y, X, Z};
}

bool UQuaverComponent::Hit(FVector WorldPoint, FVector WorldImpulse)
{
    if (!bReady) return false;
    const FTransform& T = GetComponentTransform();
    const std::array<float, 3> Point = ToPortraitDirection(T.InverseTransformPosition(WorldPoint) / UnitsPerMetre);
    const std::array<float, 3> Impulse = ToPortraitDirection(T.InverseTransformVector(WorldImpulse) / UnitsPerMetre);
    return static_cast<bool>(Player.hit(Point, Impulse));
}

void UQuaverComponent::BeginPlay()
{
    Super::BeginPlay();
    const FString Path = FPaths::Combine(FPaths::ProjectContentDir(), PortraitFile);
    TArray<uint8> Raw;
    if (!FFileHelper::LoadFileToArray(Raw, *Path))
    {
        UE_LOG(LogTemp, Error, TEXT("quaver: cannot read %s"), *Path);
        return;
    }
    Bytes.Append(Raw);
    auto Opened = quaver::portrait::open(Bytes.GetData(), Bytes.Num());
    if (!Opened)
    {
        UE_LOG(LogTemp, Error, TEXT("quaver: %s: %s"), *Path, UTF8_TO_TCHAR(quaver::describe(Opened.code())));
        return;
    }
    Portrait = *Opened;
    if (auto U = Portrait.up_axis()) Up = *U;
    auto Created = quaver::player::create(Portrait);
    if (!Created) return;
    Player = std::move(*Created);

    for (uint32 i = 0; i < Portrait.excitation_count(); i++)
    {
        auto Name = Portrait.excitation_name(i);
        if (!Name)
        {
            Palette.Add(FString::FromInt(i));
            continue;
        }
        FUTF8ToTCHAR Converted(Name->data(), int32(Name->size())); // not NUL-terminated
        Palette.Add(FString(Converted.Length(), Converted.Get()));
    }
    const uint32 N = Portrait.vertex_count();
    Positions.resize(3 * size_t(N));
    Normals.resize(3 * size_t(N));
    Vertices.SetNum(N);
    VertexNormals.SetNum(N);
    if (Portrait.transfer())
    {
        Occlusion.resize(size_t(N));
        VertexColors.SetNum(N);
    }
    std::vector<uint32_t> Indices(3 * size_t(Portrait.info().triangle_count));
    Portrait.triangles(Indices);
    TArray<int32> Triangles;
    for (size_t t = 0; t + 2 < Indices.size(); t += 3)
    {
        Triangles.Add(Indices[t]);
        Triangles.Add(Indices[t + 2]); // mirrored axes: reverse the winding
        Triangles.Add(Indices[t + 1]);
    }
    Player.positions(Positions);
    for (uint32 v = 0; v < N; v++) Vertices[v] = ToUnreal(&Positions[3 * v]);
    CreateMeshSection(0, Vertices, Triangles, TArray<FVector>(), TArray<FVector2D>(), TArray<FColor>(), TArray<FProcMeshTangent>(), false);
    bReady = true;
}

bool UQuaverComponent::Excite(const FString& Name, float Strength)
{
    if (!bReady) return false;
    auto Index = Portrait.find_excitation(TCHAR_TO_UTF8(*Name));
    return Index && Player.excite_scaled(*Index, Strength) == QV_OK;
}

bool UQuaverComponent::ExciteIndex(int32 Index, float Strength)
{
    return bReady && Index >= 0 && Player.excite_scaled(uint32(Index), Strength) == QV_OK;
}

bool UQuaverComponent::ExciteBetween(const FString& A, const FString& B, float Weight)
{
    if (!bReady) return false;
    auto IndexA = Portrait.find_excitation(TCHAR_TO_UTF8(*A));
    auto IndexB = Portrait.find_excitation(TCHAR_TO_UTF8(*B));
    return IndexA && IndexB && Player.excite_mix(*IndexA, *IndexB, Weight) == QV_OK;
}

void UQuaverComponent::TickComponent(float DeltaTime, ELevelTick TickType, FActorComponentTickFunction* ThisTickFunction)
{
    Super::TickComponent(DeltaTime, TickType, ThisTickFunction);
    if (!bReady || Player.advance(DeltaTime) != QV_OK || Player.positions(Positions) != QV_OK) return;
    const uint32 N = Portrait.vertex_count();
    for (uint32 v = 0; v < N; v++) Vertices[v] = ToUnreal(&Positions[3 * v]);
    if (Portrait.info().has_normals && Player.normals(Normals, Positions) == QV_OK)
    {
        for (uint32 v = 0; v < N; v++) VertexNormals[v] = ToUnrealDirection(&Normals[3 * v]);
    }
    if (auto B = Player.box())
    {
        const FVector A = ToUnreal(B->min), C = ToUnreal(B->max);
        Box = FBox(A.ComponentMin(C), A.ComponentMax(C));
    }
    if (!Occlusion.empty() && Player.ambient_occlusion(Occlusion) == QV_OK)
    {
        for (uint32 v = 0; v < N; v++)
        {
            const uint8 G = uint8(FMath::RoundToInt(255.0f * Occlusion[v]));
            VertexColors[v] = FColor(G, G, G, 255);
        }
    }
    UpdateMeshSection(0, Vertices, VertexNormals, TArray<FVector2D>(), VertexColors, TArray<FProcMeshTangent>());
    UpdateBounds();
}

FBoxSphereBounds UQuaverComponent::CalcBounds(const FTransform& LocalToWorld) const
{
    if (bReady && Box.IsValid) return FBoxSphereBounds(Box).TransformBy(LocalToWorld);
    return Super::CalcBounds(LocalToWorld);
}
