/*
 * test_support.c: MwSupports: support columns under overhangs.
 */
#include "common.h"

/* ------------------------------------------------------------------------ */
/* Support columns.                                                          */

static void test_supports(void)
{
    /* Two unit cubes, the second floating 1 above the first: its bottom face (2
       triangles) overhangs and lands on the first's top (length 1); the first
       rests on the bed and needs nothing. */
    double xyz[48];
    uint32_t tri[72];
    size_t i, needed;
    MwMesh *m;
    MwSupports *s = NULL;
    MwSupportSummary sum;
    MwSupportColumn cols[4];
    MwSupportSettings st;

    EXPECT_ERR(mw_support_settings_default(NULL), MW_ERR_NULL_POINTER, "out");
    if (!EXPECT_OK(mw_support_settings_default(&st)))
        return;
    CHECK_NEAR(st.threshold_deg, 45.0, 0);
    CHECK(!st.has_bed_z);
    for (i = 0; i < 24; ++i) {
        xyz[i] = CUBE_XYZ[i];
        xyz[24 + i] = CUBE_XYZ[i] + (i % 3 == 2 ? 2.0 : 0.0);
    }
    for (i = 0; i < 36; ++i) {
        tri[i] = CUBE_TRI[i];
        tri[36 + i] = CUBE_TRI[i] + 8;
    }
    m = MAKE_MESH(xyz, 48, tri, 72, 0);
    if (m == NULL)
        return;
    if (EXPECT_OK(mw_supports(m, NULL, &s))) {
        if (EXPECT_OK(mw_supports_summary(s, &sum))) {
            CHECK_SIZE(sum.count, 2);
            CHECK_SIZE(sum.bottom, 0);
            CHECK_SIZE(sum.non_bottom, 2);
            CHECK_NEAR(sum.length.min, 1.0, 1e-12);
            CHECK_NEAR(sum.length.max, 1.0, 1e-12);
            CHECK_NEAR(sum.length.median, 1.0, 1e-12);
            CHECK_NEAR(sum.length.sum, 2.0, 1e-12);
            CHECK_NEAR(sum.bed_z, 0.0, 0);
        }
        needed = 0;
        EXPECT_ERR(mw_supports_columns(s, cols, 1, &needed), MW_ERR_BUFFER_TOO_SMALL, "");
        CHECK_SIZE(needed, 2);
        if (EXPECT_OK(mw_supports_columns(s, cols, 4, &needed)))
            for (i = 0; i < 2; ++i) {
                CHECK_NEAR(cols[i].top[2], 2.0, 1e-12);
                CHECK_NEAR(cols[i].bottom_z, 1.0, 1e-12);
                CHECK(!cols[i].on_bed);
                CHECK(cols[i].face >= 12 && cols[i].face < 14); /* the upper cube's z = 0 face */
            }
        mw_supports_free(s);
    }
    /* A bed 1 below: the lower cube's bottom needs two columns of length 1 too. */
    st.has_bed_z = true;
    st.bed_z = -1.0;
    if (EXPECT_OK(mw_supports(m, &st, &s))) {
        if (EXPECT_OK(mw_supports_summary(s, &sum))) {
            CHECK_SIZE(sum.count, 4);
            CHECK_SIZE(sum.bottom, 2);
            CHECK_SIZE(sum.non_bottom, 2);
            CHECK_NEAR(sum.length.mean, 1.0, 1e-12);
        }
        mw_supports_free(s);
    }
    st.has_bed_z = false;
    st.threshold_deg = 90.0;
    EXPECT_ERR(mw_supports(m, &st, &s), MW_ERR_INVALID_ARGUMENT, "threshold_deg");
    st.threshold_deg = NAN;
    EXPECT_ERR(mw_supports(m, &st, &s), MW_ERR_INVALID_ARGUMENT, "threshold_deg");
    EXPECT_ERR(mw_supports(NULL, NULL, &s), MW_ERR_NULL_POINTER, "mesh");
    EXPECT_ERR(mw_supports(m, NULL, NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_supports_summary(NULL, &sum), MW_ERR_NULL_POINTER, "supports");
    mw_supports_free(NULL);
    mw_mesh_free(m);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)data_dir;
    (void)tmp_dir;
    test_supports();
}
