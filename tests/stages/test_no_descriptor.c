/*
 * test_no_descriptor.c: a shared library without the gp_stage_descriptor symbol. The host must
 * refuse it with "... is not a granpipe stage: no gp_stage_descriptor symbol ...".
 */
#include <granpipe/stage.h>

int gp_test_no_descriptor_unused(void);
int gp_test_no_descriptor_unused(void) /* hidden by -fvisibility=hidden */
{
    return 42;
}
