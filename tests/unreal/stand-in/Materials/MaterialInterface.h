// Stand-in (see CoreMinimal.h).
#pragma once
#include "CoreMinimal.h"
class UMaterialInterface : public UObject {};
