/*
 * dem_common.c: what dem.tumbler and dem.heap share: applying the contact and time-step
 * parameters to the engine, the callback block size, and resuming from a scratch checkpoint.
 */
#include "dem_common.h"

#include <math.h>
#include <stdlib.h>

void dem_numerics_apply(const struct dem_numerics *n, struct gp_dem_params *p)
{
    p->dt = n->dt;
    p->t_c = n->t_c;
    p->e = n->e;
    p->mu = n->mu;
}

uint64_t dem_block_steps(double dt, uint64_t frame_every)
{
    uint64_t want = (uint64_t)fmax(1, floor(2.5e-3 / dt));
    for (uint64_t b = want; b > 1; b--)
        if (frame_every % b == 0) return b;
    return 1;
}

int dem_resume(struct dem_loop *L, struct dem_surface_hist *fs)
{
    char err[1400];
    struct gp_dem *sim = NULL;
    int32_t *img = NULL;
    double *lw = NULL;
    size_t n = 0;
    int rc = dem_ckpt_load(L->scratch, L->api->threads(L->task), &L->st, &sim, &img, &lw, &n, fs,
                           L->archive, err, sizeof err);
    if (rc < 0) return -L->api->error(L->task, GP_EIO, "%s", err);
    if (rc == 0) return 0;
    L->sim = sim;
    free(L->img);
    free(L->last_wrapped);
    L->img = img;
    L->last_wrapped = lw;
    L->nimg = n;
    L->api->metric(L->task, "resumed_step", (double)L->st.step, "1");
    L->api->log(L->task, GP_LOG_INFO, "resuming from checkpoint %llu at step %llu",
                (unsigned long long)L->st.gen, (unsigned long long)L->st.step);
    return 1;
}
