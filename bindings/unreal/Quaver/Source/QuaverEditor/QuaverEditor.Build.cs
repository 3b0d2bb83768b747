using UnrealBuildTool;

public class QuaverEditor : ModuleRules
{
    public QuaverEditor(ReadOnlyTargetRules Target) : base(Target)
    {
        PCHUsage = PCHUsageMode.UseExplicitOrSharedPCHs;
        CppStandard = CppStandardVersion.Cpp17;
        PublicDependencyModuleNames.AddRange(new string[] { "Core", "CoreUObject", "Engine", "UnrealEd", "Quaver", "QuaverLibrary" });
    }
}
