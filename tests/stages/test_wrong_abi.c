/*
 * test_wrong_abi.c: test.wrong_abi, a stage built for stage ABI 99.0. The host must refuse the
 * library (naming abi_major) before calling anything of it; the registry warns and skips it.
 * In its own library because a refused ABI takes the whole library with it.
 */
#include <granpipe/stage.h>

#include <stddef.h>

static const struct gp_param_spec params[] = {{0}};
static const struct gp_port_spec ports[] = {{0}};

static int create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                  void **state)
{
    return GP_EINTERNAL; /* never called */
}
static int run(void *state)
{
    return GP_EINTERNAL;
}
static void destroy(void *state)
{
}

static const struct gp_stage_desc desc = {
    .abi_major = 99,
    .abi_minor = 0,
    .struct_size = (uint32_t)sizeof(struct gp_stage_desc),
    .abi = GP_ABI_VALUES_INIT,
    .name = "test.wrong_abi",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .summary = "a stage built for another stage ABI (refused by the host)",
    .params = params,
    .cfg_size = 0,
    .ports = ports,
    .create = create,
    .run = run,
    .destroy = destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &desc : NULL;
}
