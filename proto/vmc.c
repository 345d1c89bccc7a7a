/* vmc.c - a hand's frame as VMC bones (vmc.h). */
#include "vmc.h"

#include <string.h>

void shg_vmc_to_unity(const double q[4], const double p[3], float uq[4], float up[3])
{
    uq[0] = (float)q[0];
    uq[1] = (float)-q[1];
    uq[2] = (float)-q[2];
    uq[3] = (float)q[3];
    up[0] = (float)-p[0];
    up[1] = (float)p[1];
    up[2] = (float)p[2];
}

void shg_vmc_bones(const shg_rig *rig, int hand, const shg_skeleton *sk, const double *angles,
                   shg_vmc_bone out[SHG_NJOINTS])
{
    for (int j = 0; j < SHG_NJOINTS; j++) {
        double q[4], o[3];
        char nb[SHG_RIG_NAME_MAX];
        int p = shg_point_of_joint(j);
        shg_rig_local(rig, hand, j, angles + 3 * j, 0, q);
        shg_rig_offset(rig, hand, p, sk->joint_offset[j], o);
        for (int k = 0; k < 3; k++)
            o[k] /= 1000;
        shg_vmc_to_unity(q, o, out[j].rot, out[j].pos);
        const char *name = shg_rig_bone(rig, hand, p, nb);
        size_t n = strlen(name);
        memcpy(out[j].name, name, n + 1);
    }
}
