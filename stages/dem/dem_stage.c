/*
 * dem_stage.c: the library's one exported symbol. dem.so holds two stages: index 0 is
 * dem.tumbler (tumbler.c), index 1 dem.heap (heap.c).
 */
#include "dem_stage_int.h"

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    switch (index) {
    case 0:
        return &dem_tumbler_desc;
    case 1:
        return &dem_heap_desc;
    default:
        return NULL;
    }
}
