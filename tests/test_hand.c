/* test_hand.c - channel table, limits and forward kinematics against
 * positions worked out by hand. */
#include "check.h"
#include "hand.h"

static void test_channel_table(void)
{
    CHECK(shg_channel_name(45) == NULL && shg_channel_name(-1) == NULL, "out of range");
    CHECK(!strcmp(shg_channel_name(0), "thumb_cmc_z"), "first channel");
    CHECK(!strcmp(shg_channel_name(22), "middle_pip_x"), "middle_pip_x is 22");
    CHECK(!strcmp(shg_channel_name(44), "little_dip_y"), "last channel");
    for (int c = 0; c < SHG_NCHAN; c++) {
        CHECK(shg_channel_find(shg_channel_name(c)) == c, "find(%d)", c);
        char expect[64];
        static const char axes[3] = {'z', 'x', 'y'};
        snprintf(expect, sizeof expect, "%s_%s_%c", shg_finger_name(c / 9),
                 strchr(shg_joint_name(c / 3), '_') + 1, axes[c % 3]);
        CHECK(!strcmp(expect, shg_channel_name(c)), "channel %d named %s, expected %s", c,
              shg_channel_name(c), expect);
        CHECK(shg_channel_finger(c) == c / 9, "finger of %d", c);
    }
    CHECK(shg_channel_find("index_pip_w") == -1, "unknown name");
}

static void test_limits(void)
{
    for (int c = 0; c < SHG_NCHAN; c++) {
        double lo, hi;
        shg_channel_limits(c, &lo, &hi);
        CHECK(lo < 0 && hi > 0, "channel %s range [%g, %g] must contain 0", shg_channel_name(c),
              lo, hi);
        if (c % 3 == SHG_AXIS_X && c >= 9)
            CHECK(hi >= 90, "finger flexion of %s must reach 90 degrees", shg_channel_name(c));
    }
}

static void test_rotation_order(void)
{
    /* shg_rot_zxy must equal Rz * Rx * Ry built from single-axis matrices */
    double z = 31, x = -47, y = 12;
    double rz[9], rx[9], ry[9], m[9];
    shg_rot_zxy(z, 0, 0, rz);
    shg_rot_zxy(0, x, 0, rx);
    shg_rot_zxy(0, 0, y, ry);
    shg_rot_zxy(z, x, y, m);
    double t[9], u[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            t[3 * i + j] = 0;
            for (int k = 0; k < 3; k++)
                t[3 * i + j] += rz[3 * i + k] * rx[3 * k + j];
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            u[3 * i + j] = 0;
            for (int k = 0; k < 3; k++)
                u[3 * i + j] += t[3 * i + k] * ry[3 * k + j];
        }
    for (int i = 0; i < 9; i++)
        CHECK_NEAR(m[i], u[i], 1e-12);
    /* single axes by hand: Rx(90) takes +Y to +Z, Rz(90) takes +Y to -X */
    shg_rot_zxy(0, 90, 0, m);
    CHECK_NEAR(m[1], 0, 1e-12);
    CHECK_NEAR(m[4], 0, 1e-12);
    CHECK_NEAR(m[7], 1, 1e-12);
    shg_rot_zxy(90, 0, 0, m);
    CHECK_NEAR(m[1], -1, 1e-12);
    CHECK_NEAR(m[4], 0, 1e-12);
}

static void test_fk_rest(void)
{
    const shg_skeleton *sk = shg_skeleton_default();
    double a[SHG_NCHAN] = {0}, pos[SHG_NPOINTS][3];
    shg_fk(sk, a, pos, NULL);
    CHECK_NEAR(pos[0][0], 0, 0);
    /* index: MCP (23,88,0) + (2,42,0) + (1,25,0) + tip (1,21,0) */
    int tip = shg_point_of_tip(SHG_INDEX);
    CHECK_NEAR(pos[tip][0], 27, 1e-12);
    CHECK_NEAR(pos[tip][1], 176, 1e-12);
    CHECK_NEAR(pos[tip][2], 0, 1e-12);
    /* middle finger length: wrist to tip 92 + 46 + 28 + 22 = 188 mm */
    tip = shg_point_of_tip(SHG_MIDDLE);
    CHECK_NEAR(pos[tip][1], 188, 1e-12);
    /* parents */
    CHECK(shg_point_parent(0) == -1, "wrist has no parent");
    CHECK(shg_point_parent(shg_point_of_joint(3)) == 0, "index MCP hangs off the wrist");
    CHECK(shg_point_parent(shg_point_of_tip(SHG_INDEX)) == shg_point_of_joint(5), "index tip");
}

static void test_fk_flexion_by_hand(void)
{
    const shg_skeleton *sk = shg_skeleton_default();
    double a[SHG_NCHAN] = {0}, pos[SHG_NPOINTS][3];
    /* index MCP flexed 90 degrees: the finger points along +Z (palm side) */
    a[shg_channel_find("index_mcp_x")] = 90;
    shg_fk(sk, a, pos, NULL);
    int pip = shg_point_of_joint(4), dip = shg_point_of_joint(5), tip = shg_point_of_tip(1);
    CHECK_NEAR(pos[pip][0], 25, 1e-9);
    CHECK_NEAR(pos[pip][1], 88, 1e-9);
    CHECK_NEAR(pos[pip][2], 42, 1e-9);
    CHECK_NEAR(pos[tip][0], 27, 1e-9);
    CHECK_NEAR(pos[tip][1], 88, 1e-9);
    CHECK_NEAR(pos[tip][2], 88, 1e-9);
    /* and the PIP another 90: the distal bones point back toward the wrist */
    a[shg_channel_find("index_pip_x")] = 90;
    shg_fk(sk, a, pos, NULL);
    CHECK_NEAR(pos[dip][0], 26, 1e-9);
    CHECK_NEAR(pos[dip][1], 63, 1e-9);
    CHECK_NEAR(pos[dip][2], 42, 1e-9);
    CHECK_NEAR(pos[tip][1], 42, 1e-9);
    CHECK_NEAR(pos[tip][2], 42, 1e-9);
    /* middle MCP abducted 90 degrees about Z: the finger points along -X */
    double b[SHG_NCHAN] = {0};
    b[shg_channel_find("middle_mcp_z")] = 90;
    shg_fk(sk, b, pos, NULL);
    int mpip = shg_point_of_joint(7);
    CHECK_NEAR(pos[mpip][0], 5 - 46, 1e-9);
    CHECK_NEAR(pos[mpip][1], 92, 1e-9);
    /* twist (Y) at the ring MCP turns the finger about the +Y axis through the
     * MCP: y is kept, the x offsets (-1, -1, -1 mm) rotate into z */
    double c[SHG_NCHAN] = {0};
    c[shg_channel_find("ring_mcp_y")] = 90;
    shg_fk(sk, c, pos, NULL);
    int rtip = shg_point_of_tip(SHG_RING);
    CHECK_NEAR(pos[rtip][0], -13, 1e-9);
    CHECK_NEAR(pos[rtip][1], 86 + 43 + 27 + 21, 1e-9);
    CHECK_NEAR(pos[rtip][2], 3, 1e-9); /* Ry(90) maps (-3, ., 0) to (0, ., 3) */
    /* bone lengths are preserved under any rotation */
    double d[SHG_NCHAN];
    for (int i = 0; i < SHG_NCHAN; i++)
        d[i] = 17.0 * ((i * 7) % 11) - 60;
    shg_fk(sk, d, pos, NULL);
    for (int p = 1; p < SHG_NPOINTS; p++) {
        int q = shg_point_parent(p);
        const double *off = (p - 1) % 4 == 3 ? sk->tip_offset[(p - 1) / 4]
                                             : sk->joint_offset[3 * ((p - 1) / 4) + (p - 1) % 4];
        double l0 = sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2]);
        double dx = pos[p][0] - pos[q][0], dy = pos[p][1] - pos[q][1], dz = pos[p][2] - pos[q][2];
        CHECK_NEAR(sqrt(dx * dx + dy * dy + dz * dz), l0, 1e-9);
    }
}

CHECK_MAIN("hand", T(test_channel_table), T(test_limits), T(test_rotation_order),
           T(test_fk_rest), T(test_fk_flexion_by_hand))
