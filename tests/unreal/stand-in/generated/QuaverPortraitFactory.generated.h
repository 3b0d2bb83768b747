// Stand-in for UnrealHeaderTool's output (see ../CoreMinimal.h): the Super typedef and
// StaticClass that GENERATED_BODY() gives UQuaverPortraitFactory.
#undef QUAVER_STANDIN_BODY
#define QUAVER_STANDIN_BODY \
  public: \
    typedef UFactory Super; \
    static UClass *StaticClass() { static UClass c; return &c; } \
  private:
