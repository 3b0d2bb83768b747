// The runtime module: the portrait asset and the component; nothing to start.
#include "Modules/ModuleManager.h"

IMPLEMENT_MODULE(FDefaultModuleImpl, Quaver)
