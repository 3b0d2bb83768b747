// Stand-in (see CoreMinimal.h): IMPLEMENT_MODULE as UE defines it for a monolithic build,
// an object of the module's class and its initialiser.
#pragma once
#include "CoreMinimal.h"
class IModuleInterface {
  public:
    virtual ~IModuleInterface() = default;
    virtual void StartupModule() {}
    virtual void ShutdownModule() {}
};
class FDefaultModuleImpl : public IModuleInterface {};
#define IMPLEMENT_MODULE(ModuleImplClass, ModuleName) \
    extern "C" IModuleInterface *InitializeModule##ModuleName() { static ModuleImplClass module; return &module; }
