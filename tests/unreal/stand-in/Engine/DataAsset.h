// Stand-in (see CoreMinimal.h).
#pragma once
#include "CoreMinimal.h"
class UDataAsset : public UObject {};
