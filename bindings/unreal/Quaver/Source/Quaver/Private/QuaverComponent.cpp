#include "QuaverComponent.h"

UQuaverComponent::UQuaverComponent()
{
    PrimaryComponentTick.bCanEverTick = true;
}

// Portraits are right-handed in metres with their own up (qv_portrait_up_axis); Unreal
// is left-handed Z-up in centimetres: turn the portrait's up onto +Y (as the glTF export
// does), take glTF's (x, y, z) to Unreal's (x, z, y) (a mirror), scale, and reverse each
// triangle's winding (below).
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
    const float X = float(U.X), Y = float(U.Z), Z = float(U.Y);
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

/// A UTF-8 span (not NUL-terminated) as an FString.
static FString ToFString(quaver::span<const char> Text)
{
    FUTF8ToTCHAR Converted(Text.data(), int32(Text.size()));
    return FString(Converted.Length(), Converted.Get());
}

void UQuaverComponent::BeginPlay()
{
    Super::BeginPlay();
    if (!Portrait || Portrait->Bytes.Num() == 0)
    {
        UE_LOG(LogTemp, Error, TEXT("quaver: no portrait set on the component"));
        return;
    }
    Bytes.Reset();
    Bytes.Append(Portrait->Bytes.GetData(), Portrait->Bytes.Num());
    auto Opened = quaver::portrait::open(Bytes.GetData(), size_t(Bytes.Num()));
    if (!Opened)
    {
        UE_LOG(LogTemp, Error, TEXT("quaver: %s: %s"), *Portrait->SourceFile, UTF8_TO_TCHAR(quaver::describe(Opened.code())));
        return;
    }
    View = *Opened;
    if (auto U = View.up_axis()) Up = *U;
    auto Created = quaver::player::create(View);
    if (!Created) return;
    Player = std::move(*Created);

    Palette.Empty();
    for (uint32 i = 0; i < View.excitation_count(); i++)
    {
        auto Name = View.excitation_name(i);
        Palette.Add(Name ? ToFString(*Name) : FString::FromInt(int32(i)));
    }
    const uint32 N = View.vertex_count();
    Positions.resize(3 * size_t(N));
    Normals.resize(3 * size_t(N));
    bRing = static_cast<bool>(View.rings());
    auto RestTangents = View.attribute_of(QV_ATTRIBUTE_TANGENT);
    if (bRing && RestTangents) Tangents.resize(4 * size_t(N));
    if (View.transfer()) Occlusion.resize(size_t(N));
    auto UV = View.attribute_of(QV_ATTRIBUTE_TEXCOORD, 0);
    auto Colors = View.attribute_of(QV_ATTRIBUTE_COLOR);
    if (Colors) RestColors.assign(Colors->data, Colors->data + 4 * size_t(N));

    std::vector<uint32_t> Indices(3 * size_t(View.info().triangle_count));
    View.triangles(Indices);
    MaterialNames.Empty();
    for (uint32 m = 0;; m++)
    {
        auto Name = View.material_name(m);
        if (!Name) break;
        MaterialNames.Add(ToFString(*Name));
    }

    Sections.clear();
    for (uint32 k = 0; k < View.primitive_count(); k++)
    {
        auto Prim = View.primitive_at(k);
        if (!Prim) break;
        FSection S;
        S.FirstVertex = Prim->first_vertex;
        S.VertexCount = Prim->vertex_count;
        const int32 Count = int32(S.VertexCount);
        S.Vertices.SetNum(Count);
        S.Normals.SetNum(Count);
        S.UV0.SetNum(Count);
        S.Colors.SetNum(Count);
        S.Tangents.SetNum(Tangents.empty() ? 0 : Count);
        for (uint32 v = 0; v < S.VertexCount; v++)
        {
            // glTF's UV convention is Unreal's (origin at the top left).
            if (UV) S.UV0[int32(v)] = FVector2D(UV->data[2 * (S.FirstVertex + v)], UV->data[2 * (S.FirstVertex + v) + 1]);
            const float* C = RestColors.empty() ? nullptr : &RestColors[4 * size_t(S.FirstVertex + v)];
            S.Colors[int32(v)] = C ? FLinearColor(C[0], C[1], C[2], C[3]) : FLinearColor(1.f, 1.f, 1.f, 1.f);
        }
        TArray<int32> Triangles;
        for (uint32 t = Prim->first_triangle; t < Prim->first_triangle + Prim->triangle_count; t++)
        {
            Triangles.Add(int32(Indices[3 * t] - S.FirstVertex));
            Triangles.Add(int32(Indices[3 * t + 2] - S.FirstVertex)); // mirrored axes: reverse the winding
            Triangles.Add(int32(Indices[3 * t + 1] - S.FirstVertex));
        }
        Sections.push_back(std::move(S));
        FSection& Made = Sections.back();
        CreateMeshSection_LinearColor(int32(k), Made.Vertices, Triangles, Made.Normals, Made.UV0, Made.Colors, Made.Tangents, false);
        if (Prim->material != QV_NO_MATERIAL && Materials.IsValidIndex(int32(Prim->material)) && Materials[int32(Prim->material)])
        {
            SetMaterial(int32(k), Materials[int32(Prim->material)]);
        }
    }
    bReady = true;
    Fill();
}

void UQuaverComponent::Fill()
{
    if (Player.positions(Positions) != QV_OK) return;
    const bool bNormals = bRing ? Player.frames(Positions, Normals, Tangents) == QV_OK : (View.info().has_normals && Player.normals(Normals, Positions) == QV_OK);
    const bool bOcclusion = !Occlusion.empty() && Player.ambient_occlusion(Occlusion) == QV_OK;
    for (size_t k = 0; k < Sections.size(); k++)
    {
        FSection& S = Sections[k];
        for (uint32 v = 0; v < S.VertexCount; v++)
        {
            const size_t At = S.FirstVertex + v;
            S.Vertices[int32(v)] = ToUnreal(&Positions[3 * At]);
            if (bNormals) S.Normals[int32(v)] = ToUnrealDirection(&Normals[3 * At]);
            if (bNormals && !Tangents.empty())
            {
                // The mirror into Unreal's axes flips the bitangent's handedness.
                S.Tangents[int32(v)] = FProcMeshTangent(ToUnrealDirection(&Tangents[4 * At]), Tangents[4 * At + 3] > 0.f);
            }
            if (bOcclusion) S.Colors[int32(v)] = FLinearColor(Occlusion[At], Occlusion[At], Occlusion[At], 1.f);
        }
        UpdateMeshSection_LinearColor(int32(k), S.Vertices, S.Normals, S.UV0, S.Colors, S.Tangents);
    }
    if (auto B = Player.box())
    {
        const FVector A = ToUnreal(B->min), C = ToUnreal(B->max);
        Box = FBox(A.ComponentMin(C), A.ComponentMax(C));
    }
    UpdateBounds();
}

bool UQuaverComponent::Excite(const FString& Name, float Strength)
{
    if (!bReady) return false;
    auto Index = View.find_excitation(TCHAR_TO_UTF8(*Name));
    return Index && Player.excite_scaled(*Index, Strength) == QV_OK;
}

bool UQuaverComponent::ExciteIndex(int32 Index, float Strength)
{
    return bReady && Index >= 0 && Player.excite_scaled(uint32(Index), Strength) == QV_OK;
}

bool UQuaverComponent::ExciteBetween(const FString& A, const FString& B, float Weight)
{
    if (!bReady) return false;
    auto IndexA = View.find_excitation(TCHAR_TO_UTF8(*A));
    auto IndexB = View.find_excitation(TCHAR_TO_UTF8(*B));
    return IndexA && IndexB && Player.excite_mix(*IndexA, *IndexB, Weight) == QV_OK;
}

void UQuaverComponent::TickComponent(float DeltaTime, ELevelTick TickType, FActorComponentTickFunction* ThisTickFunction)
{
    Super::TickComponent(DeltaTime, TickType, ThisTickFunction);
    if (bReady && Player.advance(DeltaTime) == QV_OK) Fill();
}

FBoxSphereBounds UQuaverComponent::CalcBounds(const FTransform& LocalToWorld) const
{
    if (bReady && Box.IsValid) return FBoxSphereBounds(Box).TransformBy(LocalToWorld);
    return Super::CalcBounds(LocalToWorld);
}
