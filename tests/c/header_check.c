/* Compiles include/quaver.h alone, as C99 and as C++17, with every warning an error. */
#include "quaver.h"

int main(void) {
    qv_portrait_info info;
    qv_status status = qv_portrait_get_info(NULL, &info);
    return status == QV_ERROR_NULL_POINTER && QV_PLAYER_ALIGNMENT == 16 ? 0 : 1;
}
