/*
 * test_kinematics.c: MwChain: DH forward kinematics and the Jacobian against closed forms.
 */
#include "common.h"

/* ------------------------------------------------------------------------ */
/* MwChain: DH forward kinematics and the Jacobian.                         */

/* Where a failed mw_chain_new / mw_chain_from_json must leave `*out`. */
#define SENTINEL_CHAIN ((MwChain *)(void *)&g_sentinel_storage)

static MwDhJoint dh_joint(double a, double alpha, double d, double theta, uint32_t kind)
{
    MwDhJoint j;
    j.a = a;
    j.alpha = alpha;
    j.d = d;
    j.theta = theta;
    j.kind = kind;
    j.lower = -HUGE_VAL;
    j.upper = HUGE_VAL;
    return j;
}

/* The planar 2-link arm: tip, frames and Jacobian against the closed form. */
/* mw_chain_dof's count (SENTINEL_SIZE when the call fails). */
static size_t chain_dof(const MwChain *c)
{
    size_t n = SENTINEL_SIZE;
    if (!EXPECT_OK(mw_chain_dof(c, &n)))
        return SENTINEL_SIZE;
    return n;
}

static void check_planar_arm(MwChain *c, double l1, double l2, const double off[3])
{
    static const double qs[4][2] = {{0.0, 0.0}, {0.3, 0.5}, {-1.2, 2.1}, {2.9, -0.7}};
    double tip[16], frames[48], jac[12];
    size_t k;
    int i;

    for (k = 0; k < 4; ++k) {
        const double q1 = qs[k][0], q2 = qs[k][1];
        const double c1 = cos(q1), s1 = sin(q1), c12 = cos(q1 + q2), s12 = sin(q1 + q2);
        const double want_tip[16] = {
            c12, -s12, 0, off[0] + l1 * c1 + l2 * c12,
            s12, c12, 0, off[1] + l1 * s1 + l2 * s12,
            0, 0, 1, off[2],
            0, 0, 0, 1,
        };
        const double want_jac[12] = {
            -l1 * s1 - l2 * s12, -l2 * s12,
            l1 * c1 + l2 * c12, l2 * c12,
            0, 0,
            0, 0,
            0, 0,
            1, 1,
        };
        fill(frames, 48, SENTINEL_DOUBLE);
        if (EXPECT_OK(mw_chain_fk(c, qs[k], 2, tip, frames, 48, NULL))) {
            for (i = 0; i < 16; ++i)
                CHECK_NEAR(tip[i], want_tip[i], 1e-12);
            /* Frame 0 is the base (a pure translation by `off`), frame 1 the
               first link, frame 2 the tip (identity tool). */
            for (i = 0; i < 16; ++i)
                CHECK_NEAR(frames[i], (i % 5 == 0) ? 1.0 : (i == 3 || i == 7 || i == 11) ? off[i / 4] : 0.0,
                           0.0);
            CHECK_NEAR(frames[16 + 0], c1, 1e-15);
            CHECK_NEAR(frames[16 + 4], s1, 1e-15);
            CHECK_NEAR(frames[16 + 3], off[0] + l1 * c1, 1e-12);
            CHECK_NEAR(frames[16 + 7], off[1] + l1 * s1, 1e-12);
            for (i = 0; i < 16; ++i)
                CHECK_NEAR(frames[32 + i], tip[i], 0.0);
        }
        fill(jac, 12, SENTINEL_DOUBLE);
        if (EXPECT_OK(mw_chain_jacobian(c, qs[k], 2, jac, 12, NULL)))
            for (i = 0; i < 12; ++i)
                CHECK_NEAR(jac[i], want_jac[i], 1e-12);
    }
    /* Frames are optional. */
    EXPECT_OK(mw_chain_fk(c, qs[1], 2, tip, NULL, 0, NULL));
    CHECK_NEAR(tip[3], off[0] + l1 * cos(0.3) + l2 * cos(0.8), 1e-12);
}

static void test_chain(const char *tmp_dir)
{
    const double l1 = 1.5, l2 = 0.8, zero[3] = {0, 0, 0};
    MwDhJoint j[2];
    MwChain *c = NULL, *bad = SENTINEL_CHAIN;
    double q[2] = {0.3, 0.5}, tip[16], frames[48], jac[12], big[64];
    size_t dof = SENTINEL_SIZE, needed = SENTINEL_SIZE;
    char path[4096];

    j[0] = dh_joint(l1, 0, 0, 0, MW_JOINT_REVOLUTE);
    j[1] = dh_joint(l2, 0, 0, 0, MW_JOINT_REVOLUTE);
    j[1].lower = -2.5;
    j[1].upper = 2.5;
    if (!EXPECT_OK(mw_chain_new(j, 2, MW_DH_STANDARD, &c)) || !CHECK(c != NULL))
        return;
    CHECK_SIZE(chain_dof(c), 2);
    EXPECT_ERR(mw_chain_dof(NULL, &dof), MW_ERR_NULL_POINTER, "chain");
    EXPECT_ERR(mw_chain_dof(c, NULL), MW_ERR_NULL_POINTER, "out");
    CHECK_SIZE(dof, SENTINEL_SIZE);
    check_planar_arm(c, l1, l2, zero);

    /* `needed`: 16 (n + 1) frame entries and 6 n Jacobian entries, on success
       and on MW_ERR_BUFFER_TOO_SMALL (so NULL, 0 asks), on no other error. */
    EXPECT_OK(mw_chain_fk(c, q, 2, tip, NULL, 0, &needed));
    CHECK_SIZE(needed, 48);
    needed = SENTINEL_SIZE;
    EXPECT_OK(mw_chain_fk(c, q, 2, tip, frames, 48, &needed));
    CHECK_SIZE(needed, 48);
    needed = SENTINEL_SIZE;
    EXPECT_ERR(mw_chain_fk(c, q, 2, tip, frames, 47, &needed), MW_ERR_BUFFER_TOO_SMALL, "48");
    CHECK_SIZE(needed, 48);
    needed = SENTINEL_SIZE;
    EXPECT_ERR(mw_chain_fk(c, q, 3, tip, frames, 48, &needed), MW_ERR_INVALID_ARGUMENT, "2 joints");
    CHECK_SIZE(needed, SENTINEL_SIZE);
    EXPECT_ERR(mw_chain_jacobian(c, q, 2, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, "12");
    CHECK_SIZE(needed, 12);
    needed = SENTINEL_SIZE;
    EXPECT_OK(mw_chain_jacobian(c, q, 2, jac, 12, &needed));
    CHECK_SIZE(needed, 12);
    needed = SENTINEL_SIZE;
    EXPECT_ERR(mw_chain_jacobian(NULL, q, 2, jac, 12, &needed), MW_ERR_NULL_POINTER, "chain");
    CHECK_SIZE(needed, SENTINEL_SIZE);

    /* A larger frames / Jacobian buffer: the tail is not touched. */
    fill(big, 64, SENTINEL_DOUBLE);
    EXPECT_OK(mw_chain_fk(c, q, 2, tip, big, 64, NULL));
    CHECK(all_equal(big + 48, 16, SENTINEL_DOUBLE));
    fill(big, 64, SENTINEL_DOUBLE);
    EXPECT_OK(mw_chain_jacobian(c, q, 2, big, 64, NULL));
    CHECK(all_equal(big + 12, 52, SENTINEL_DOUBLE));

    /* Bad FK / Jacobian calls write nothing. */
    fill(tip, 16, SENTINEL_DOUBLE);
    fill(frames, 48, SENTINEL_DOUBLE);
    fill(jac, 12, SENTINEL_DOUBLE);
    EXPECT_ERR(mw_chain_fk(NULL, q, 2, tip, frames, 48, NULL), MW_ERR_NULL_POINTER, "chain");
    EXPECT_ERR(mw_chain_fk(c, NULL, 2, tip, frames, 48, NULL), MW_ERR_NULL_POINTER, "q");
    EXPECT_ERR(mw_chain_fk(c, NULL, 0, tip, frames, 48, NULL), MW_ERR_NULL_POINTER, "q");
    EXPECT_ERR(mw_chain_fk(c, q, 2, NULL, frames, 48, NULL), MW_ERR_NULL_POINTER, "tip");
    EXPECT_ERR(mw_chain_fk(c, q, 2, tip, NULL, 48, NULL), MW_ERR_NULL_POINTER, "frames");
    EXPECT_ERR(mw_chain_fk(c, q, 1, tip, frames, 48, NULL), MW_ERR_INVALID_ARGUMENT, "2 joints");
    EXPECT_ERR(mw_chain_fk(c, q, 3, tip, frames, 48, NULL), MW_ERR_INVALID_ARGUMENT, "2 joints");
    EXPECT_ERR(mw_chain_fk(c, q, 2, tip, frames, 47, NULL), MW_ERR_BUFFER_TOO_SMALL, "48");
    EXPECT_ERR(mw_chain_fk(c, q, 2, tip, frames, 16, NULL), MW_ERR_BUFFER_TOO_SMALL, NULL);
    EXPECT_ERR(mw_chain_jacobian(NULL, q, 2, jac, 12, NULL), MW_ERR_NULL_POINTER, "chain");
    EXPECT_ERR(mw_chain_jacobian(c, NULL, 2, jac, 12, NULL), MW_ERR_NULL_POINTER, "q");
    EXPECT_ERR(mw_chain_jacobian(c, q, 2, NULL, 12, NULL), MW_ERR_NULL_POINTER, "jac");
    EXPECT_ERR(mw_chain_jacobian(c, q, 1, jac, 12, NULL), MW_ERR_INVALID_ARGUMENT, "2 joints");
    EXPECT_ERR(mw_chain_jacobian(c, q, 2, jac, 11, NULL), MW_ERR_BUFFER_TOO_SMALL, "12");
    EXPECT_ERR(mw_chain_jacobian(c, q, 2, jac, 0, NULL), MW_ERR_BUFFER_TOO_SMALL, NULL);
    q[1] = NAN;
    EXPECT_ERR(mw_chain_fk(c, q, 2, tip, frames, 48, NULL), MW_ERR_INVALID_ARGUMENT, "q[1]");
    EXPECT_ERR(mw_chain_jacobian(c, q, 2, jac, 12, NULL), MW_ERR_INVALID_ARGUMENT, "q[1]");
    q[1] = -HUGE_VAL;
    EXPECT_ERR(mw_chain_fk(c, q, 2, tip, NULL, 0, NULL), MW_ERR_INVALID_ARGUMENT, "not finite");
    q[1] = 0.5;
    /* FK does not apply limits: beyond the upper limit of joint 1 is fine. */
    q[1] = 3.0;
    EXPECT_OK(mw_chain_fk(c, q, 2, big, NULL, 0, NULL));
    CHECK_NEAR(big[3], l1 * cos(0.3) + l2 * cos(3.3), 1e-12);
    q[1] = 0.5;
    CHECK(all_equal(tip, 16, SENTINEL_DOUBLE));
    CHECK(all_equal(frames, 48, SENTINEL_DOUBLE));
    CHECK(all_equal(jac, 12, SENTINEL_DOUBLE));
    mw_chain_free(c);
    c = NULL;

    /* A prismatic joint moves the tip by exactly q along its axis (the z axis
       of frame 1, here tilted by alpha = pi/2 of the first joint into the
       plane). */
    j[0] = dh_joint(l1, MW_PI / 2, 0, 0.4, MW_JOINT_REVOLUTE);
    j[1] = dh_joint(0, 0, 0.2, 0, MW_JOINT_PRISMATIC);
    if (EXPECT_OK(mw_chain_new(j, 2, MW_DH_STANDARD, &c)) && CHECK(c != NULL)) {
        double t0[16], t1[16], f[48], jp[12];
        const double q0[2] = {0.7, 0.0}, qp[2] = {0.7, 0.35};
        int i;
        EXPECT_OK(mw_chain_fk(c, q0, 2, t0, f, 48, NULL));
        EXPECT_OK(mw_chain_fk(c, qp, 2, t1, NULL, 0, NULL));
        for (i = 0; i < 3; ++i) {
            /* frame 1's z axis is column 2 of its rotation */
            CHECK_NEAR(t1[4 * i + 3] - t0[4 * i + 3], 0.35 * f[16 + 4 * i + 2], 1e-12);
            /* the orientation does not change */
            CHECK_NEAR(t1[4 * i], t0[4 * i], 1e-15);
            CHECK_NEAR(t1[4 * i + 1], t0[4 * i + 1], 1e-15);
            CHECK_NEAR(t1[4 * i + 2], t0[4 * i + 2], 1e-15);
        }
        /* the axis is a unit vector in the base's xy plane */
        CHECK_NEAR(f[16 + 2] * f[16 + 2] + f[16 + 6] * f[16 + 6], 1.0, 1e-15);
        CHECK_NEAR(f[16 + 10], 0.0, 1e-15);
        /* the prismatic column of the Jacobian is [axis; 0] */
        if (EXPECT_OK(mw_chain_jacobian(c, qp, 2, jp, 12, NULL)))
            for (i = 0; i < 3; ++i) {
                CHECK_NEAR(jp[2 * i + 1], f[16 + 4 * i + 2], 1e-15);
                CHECK_NEAR(jp[2 * (i + 3) + 1], 0.0, 0.0);
            }
        mw_chain_free(c);
        c = NULL;
    }
    /* The modified convention builds too, and differs from standard. */
    j[0] = dh_joint(l1, 0, 0, 0, MW_JOINT_REVOLUTE);
    j[1] = dh_joint(l2, 0, 0, 0, MW_JOINT_REVOLUTE);
    if (EXPECT_OK(mw_chain_new(j, 2, MW_DH_MODIFIED, &c)) && CHECK(c != NULL)) {
        /* Craig: A_1 = Tx(a_0 = l1) Rz(q1): the tip is l1 + l2 cos(q1) ... */
        const double qm[2] = {0.3, 0.5};
        EXPECT_OK(mw_chain_fk(c, qm, 2, tip, NULL, 0, NULL));
        CHECK_NEAR(tip[3], l1 + l2 * cos(0.3), 1e-12);
        CHECK_NEAR(tip[7], l2 * sin(0.3), 1e-12);
        mw_chain_free(c);
        c = NULL;
    }

    /* Bad builds leave *out alone. */
    EXPECT_ERR(mw_chain_new(NULL, 2, MW_DH_STANDARD, &bad), MW_ERR_NULL_POINTER, "joints");
    EXPECT_ERR(mw_chain_new(j, 2, MW_DH_STANDARD, NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_chain_new(j, 0, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "no joints");
    EXPECT_ERR(mw_chain_new(NULL, 0, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "no joints");
    EXPECT_ERR(mw_chain_new(j, 2, 2, &bad), MW_ERR_INVALID_ARGUMENT, "MW_DH_STANDARD");
    j[1].kind = 2;
    EXPECT_ERR(mw_chain_new(j, 2, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "joints[1].kind");
    j[1].kind = MW_JOINT_REVOLUTE;
    j[1].a = NAN;
    EXPECT_ERR(mw_chain_new(j, 2, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "not finite");
    j[1].a = HUGE_VAL;
    EXPECT_ERR(mw_chain_new(j, 2, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "not finite");
    j[1].a = l2;
    j[0].theta = NAN;
    EXPECT_ERR(mw_chain_new(j, 2, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "theta");
    j[0].theta = 0;
    j[0].lower = 1.0;
    j[0].upper = -1.0;
    EXPECT_ERR(mw_chain_new(j, 2, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "limits");
    j[0].lower = NAN;
    j[0].upper = 1.0;
    EXPECT_ERR(mw_chain_new(j, 2, MW_DH_STANDARD, &bad), MW_ERR_INVALID_ARGUMENT, "limits");
    j[0].lower = -HUGE_VAL; /* one-sided limits are fine */
    if (EXPECT_OK(mw_chain_new(j, 2, MW_DH_STANDARD, &c)))
        mw_chain_free(c);
    c = NULL;
    CHECK(bad == SENTINEL_CHAIN);

    /* From a DH file: the same arm on a base translated by (10, 20, 30). */
    join(path, sizeof path, tmp_dir, "arm.dh.json");
    {
        static const char text[] =
            "{\n"
            "  \"convention\": \"standard\",\n"
            "  \"joints\": [\n"
            "    {\"a\": 1.5, \"alpha\": 0, \"d\": 0, \"theta\": 0, \"type\": \"revolute\", \"name\": \"shoulder\"},\n"
            "    {\"a\": 0.8, \"alpha\": 0, \"d\": 0, \"theta\": 0, \"type\": \"revolute\", \"limits\": [-2.5, 2.5]}\n"
            "  ],\n"
            "  \"base\": [1,0,0,10, 0,1,0,20, 0,0,1,30, 0,0,0,1]\n"
            "}\n";
        const double off[3] = {10, 20, 30};
        CHECK(write_file(path, text, sizeof text - 1));
        if (EXPECT_OK(mw_chain_from_json(path, &c)) && CHECK(c != NULL)) {
            CHECK_SIZE(chain_dof(c), 2);
            check_planar_arm(c, l1, l2, off);
            mw_chain_free(c);
            c = NULL;
        }
    }
    {
        static const char truncated[] = "{\"joints\": [\n  {\"a\": 1.5, \"alpha\": 0,\n";
        static const char hinge[] = "{\"joints\": [\n {\"a\":1,\"alpha\":0,\"d\":0,\"theta\":0,\"type\":\"hinge\"}]}";
        static const char unknown[] = "{\"joints\": [{\"a\":1,\"alpha\":0,\"d\":0,\"theta\":0,\"type\":\"revolute\"}], \"bse\": 1}";
        static const char empty[] = "{\"joints\": []}";
        static const char shear[] = "{\"joints\": [{\"a\":1,\"alpha\":0,\"d\":0,\"theta\":0,\"type\":\"revolute\"}],"
                                    " \"base\": [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}";
        static const char limits[] = "{\"joints\": [{\"a\":1,\"alpha\":0,\"d\":0,\"theta\":0,\"type\":\"revolute\","
                                     " \"limits\": [1, -1]}]}";
        join(path, sizeof path, tmp_dir, "bad.dh.json");
        CHECK(write_file(path, truncated, sizeof truncated - 1));
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_PARSE, "line 3");
        CHECK(write_file(path, hinge, sizeof hinge - 1));
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_PARSE, "hinge");
        CHECK(write_file(path, unknown, sizeof unknown - 1));
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_PARSE, "bse");
        CHECK(write_file(path, empty, sizeof empty - 1));
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_INVALID_ARGUMENT, "no joints");
        CHECK(write_file(path, shear, sizeof shear - 1));
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_INVALID_ARGUMENT, "base");
        CHECK(write_file(path, limits, sizeof limits - 1));
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_INVALID_ARGUMENT, "limits");
        CHECK(write_file(path, "", 0));
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_PARSE, NULL);
        join(path, sizeof path, tmp_dir, "missing.dh.json");
        EXPECT_ERR(mw_chain_from_json(path, &bad), MW_ERR_IO, "missing.dh.json");
        EXPECT_ERR(mw_chain_from_json(tmp_dir, &bad), MW_ERR_IO, NULL);
        EXPECT_ERR(mw_chain_from_json(NULL, &bad), MW_ERR_NULL_POINTER, "path");
        EXPECT_ERR(mw_chain_from_json("", &bad), MW_ERR_INVALID_ARGUMENT, "empty");
        join(path, sizeof path, tmp_dir, "arm.dh.json");
        EXPECT_ERR(mw_chain_from_json(path, NULL), MW_ERR_NULL_POINTER, "out");
        CHECK(bad == SENTINEL_CHAIN);
    }
    mw_chain_free(NULL);
}

/* A DH path that is no regular file, or no UTF-8: refused at once. */
static void test_chain_files(const char *tmp_dir)
{
    MwChain *c = SENTINEL_CHAIN;
    char path[4096];

    join(path, sizeof path, tmp_dir, "zero.dh.json");
    if (CHECK(symlink("/dev/zero", path) == 0))
        EXPECT_ERR(mw_chain_from_json(path, &c), MW_ERR_IO, "not a regular file");
    EXPECT_ERR(mw_chain_from_json(tmp_dir, &c), MW_ERR_IO, "directory");
    join(path, sizeof path, tmp_dir, "latin1.dh.json");
    if (CHECK(write_file(path, "{\"joints\": \"\xff\"}", 15)))
        EXPECT_ERR(mw_chain_from_json(path, &c), MW_ERR_PARSE, "line 1: invalid UTF-8 at byte 12");
    CHECK(c == SENTINEL_CHAIN);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)data_dir;
    test_chain(tmp_dir);
    test_chain_files(tmp_dir);
}
