// The editor module: the .qvp import factory; nothing to start.
#include "Modules/ModuleManager.h"

IMPLEMENT_MODULE(FDefaultModuleImpl, QuaverEditor)
