// Stand-in for UnrealHeaderTool's output (see ../CoreMinimal.h): the Super typedef and
// StaticClass that GENERATED_BODY() gives UQuaverComponent.
#undef QUAVER_STANDIN_BODY
#define QUAVER_STANDIN_BODY \
  public: \
    typedef UProceduralMeshComponent Super; \
    static UClass *StaticClass() { static UClass c; return &c; } \
  private:
