// A stand-in for the few Unreal Engine 5 declarations the quaver plugin uses, so
// tests/unreal.rs can compile the plugin's sources with clang without Unreal. What it
// reproduces exactly is UE's macro environment, the part that breaks third-party code:
// check, verify, ensure, checkf and TEXT are function-like macros defined before any
// plugin header, as AssertionMacros.h and Platform.h define them; UCLASS, UPROPERTY,
// UFUNCTION and GENERATED_BODY expand to nothing as UHT's output does for a compiler.
// The types are shells with Unreal's names and the signatures the plugin calls; their
// bodies do nothing. It proves the sources are valid C++17 in that environment, not that
// they link or behave inside Unreal.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

typedef int32_t int32;
typedef uint32_t uint32;
typedef uint8_t uint8;
typedef int64_t int64;
typedef char16_t TCHAR;

#define LIKELY(x) (x)
#define UNLIKELY(x) (x)
#define TEXT(x) u##x
#define PLATFORM_BREAK() __builtin_trap()
struct FDebug {
    static void CheckVerifyFailed(const char *, const char *, int, const TCHAR *) {}
    static bool OptionallyLogFormattedEnsureMessageReturningFalse(bool, const char *, const char *, int, const TCHAR *) { return false; }
};
#define check(expr) { if (UNLIKELY(!(expr))) { FDebug::CheckVerifyFailed(#expr, __FILE__, __LINE__, TEXT("")); PLATFORM_BREAK(); } }
#define checkf(expr, format, ...) { if (UNLIKELY(!(expr))) { FDebug::CheckVerifyFailed(#expr, __FILE__, __LINE__, format, ##__VA_ARGS__); PLATFORM_BREAK(); } }
#define verify(expr) { if (UNLIKELY(!(expr))) { FDebug::CheckVerifyFailed(#expr, __FILE__, __LINE__, TEXT("")); PLATFORM_BREAK(); } }
#define ensure(expr) (LIKELY(!!(expr)) || FDebug::OptionallyLogFormattedEnsureMessageReturningFalse(true, #expr, __FILE__, __LINE__, TEXT("")))

#define UCLASS(...)
#define USTRUCT(...)
#define UPROPERTY(...)
#define UFUNCTION(...)
// UHT's GENERATED_BODY expands to what the class's .generated.h defines (its Super and
// StaticClass); the stand-ins in generated/ define QUAVER_STANDIN_BODY for their class.
#define GENERATED_BODY() QUAVER_STANDIN_BODY
#define QUAVER_API
#define QUAVEREDITOR_API

struct FLogCategoryBase {};
extern FLogCategoryBase LogTemp;
enum class ELogVerbosity { Error, Warning, Log };
#define UE_LOG(Category, Verbosity, Format, ...) ((void)(Category), (void)(Format))

template <class T, class Allocator = void> class TArray {
  public:
    int32 Num() const { return int32(items.size()); }
    T *GetData() { return items.data(); }
    const T *GetData() const { return items.data(); }
    void SetNum(int32 n) { items.resize(size_t(n)); }
    void SetNumUninitialized(int32 n) { items.resize(size_t(n)); }
    int32 Add(const T &x) { items.push_back(x); return Num() - 1; }
    void Append(const T *x, int32 n) { items.insert(items.end(), x, x + n); }
    template <class A> void Append(const TArray<T, A> &other) { items.insert(items.end(), other.GetData(), other.GetData() + other.Num()); }
    void Empty() { items.clear(); }
    void Reset() { items.clear(); }
    T &operator[](int32 i) { return items[size_t(i)]; }
    const T &operator[](int32 i) const { return items[size_t(i)]; }
    bool IsValidIndex(int32 i) const { return i >= 0 && i < Num(); }

  private:
    std::vector<T> items;
};
template <int Alignment> struct TAlignedHeapAllocator {};

class FString {
  public:
    FString() = default;
    FString(const TCHAR *) {}
    FString(int32, const TCHAR *) {}
    static FString FromInt(int32) { return FString(); }
    const TCHAR *operator*() const { return u""; }
    bool IsEmpty() const { return true; }
};
class FName {
  public:
    FName() = default;
    FName(const TCHAR *) {}
    FName(const FString &) {}
};
struct FUTF8ToTCHAR {
    FUTF8ToTCHAR(const char *, int32) {}
    int32 Length() const { return 0; }
    const TCHAR *Get() const { return u""; }
};
#define TCHAR_TO_UTF8(x) ((const char *)(x))
#define UTF8_TO_TCHAR(x) (u"")

struct FVector {
    double X = 0, Y = 0, Z = 0;
    FVector() = default;
    FVector(double x, double y, double z) : X(x), Y(y), Z(z) {}
    FVector operator*(double s) const { return FVector(X * s, Y * s, Z * s); }
    FVector operator/(double s) const { return FVector(X / s, Y / s, Z / s); }
    FVector operator+(const FVector &o) const { return FVector(X + o.X, Y + o.Y, Z + o.Z); }
    FVector ComponentMin(const FVector &o) const { return FVector(X < o.X ? X : o.X, Y < o.Y ? Y : o.Y, Z < o.Z ? Z : o.Z); }
    FVector ComponentMax(const FVector &o) const { return FVector(X > o.X ? X : o.X, Y > o.Y ? Y : o.Y, Z > o.Z ? Z : o.Z); }
};
struct FVector2D {
    double X = 0, Y = 0;
    FVector2D() = default;
    FVector2D(double x, double y) : X(x), Y(y) {}
};
struct FLinearColor {
    float R = 0, G = 0, B = 0, A = 1;
    FLinearColor() = default;
    FLinearColor(float r, float g, float b, float a = 1.0f) : R(r), G(g), B(b), A(a) {}
};
struct FColor {
    uint8 R = 0, G = 0, B = 0, A = 255;
    FColor() = default;
    FColor(uint8 r, uint8 g, uint8 b, uint8 a = 255) : R(r), G(g), B(b), A(a) {}
};
struct FBox {
    FVector Min, Max;
    bool IsValid = false;
    FBox() = default;
    FBox(const FVector &a, const FVector &b) : Min(a), Max(b), IsValid(true) {}
};
struct FTransform {
    FVector InverseTransformPosition(const FVector &v) const { return v; }
    FVector InverseTransformVector(const FVector &v) const { return v; }
};
struct FBoxSphereBounds {
    FBoxSphereBounds() = default;
    explicit FBoxSphereBounds(const FBox &) {}
    FBoxSphereBounds TransformBy(const FTransform &) const { return *this; }
};
struct FMath {
    static int32 RoundToInt(float x) { return int32(x + 0.5f); }
};

class UObject {
  public:
    virtual ~UObject() = default;
    void MarkPackageDirty() {}
};
template <class T> using TObjectPtr = T *;
class UClass {};
template <class T> UClass *StaticClassOf() { static UClass c; return &c; }
enum EObjectFlags : int32 { RF_NoFlags = 0, RF_Public = 1, RF_Standalone = 2, RF_Transactional = 8 };
inline EObjectFlags operator|(EObjectFlags a, EObjectFlags b) { return EObjectFlags(int32(a) | int32(b)); }
template <class T> T *NewObject(UObject *, const UClass *, FName = FName(), EObjectFlags = RF_NoFlags) { return nullptr; }
