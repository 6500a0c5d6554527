/*
 * test_rig.c: MwRig and MwPoser: the shipped rigs, presets, limits and posing a mesh.
 */
#include "common.h"

static void test_rig(const char *data_dir)
{
    char path[4096];
    MwRig *rig = NULL;
    MwPoser *poser = NULL;
    MwMesh *m = NULL, *posed = NULL, *untouched = SENTINEL_MESH;
    MwPoseReport rep;
    MwMeasures before, after;
    double q[20], lim[40], *xyz = NULL, *got = NULL, worst;
    size_t dof = SENTINEL_SIZE, count = SENTINEL_SIZE, needed = SENTINEL_SIZE, n, len, len2, i;
    const char *name;

    join(path, sizeof path, MW_RIG_DIR, "hand_webxr_right.rig.json");
    EXPECT_OK(mw_rig_load(path, &rig));
    if (rig == NULL)
        return;
    EXPECT_OK(mw_rig_dof(rig, &dof));
    CHECK_SIZE(dof, 20);
    name = mw_rig_joint_name(rig, 0);
    CHECK(name != NULL && strcmp(name, "thumb.cmc_abduction") == 0);
    CHECK(mw_last_error()[0] == '\0');
    /* A NULL name says why in mw_last_error(). */
    CHECK(mw_rig_joint_name(rig, 20) == NULL);
    CHECK(strstr(mw_last_error(), "joint 20 does not exist (there are 20)") != NULL);
    CHECK(mw_rig_joint_name(NULL, 0) == NULL);
    CHECK(strstr(mw_last_error(), "rig") != NULL);
    EXPECT_ERR(mw_rig_limits(rig, lim, 39, NULL), MW_ERR_BUFFER_TOO_SMALL, "40");
    EXPECT_ERR(mw_rig_limits(rig, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, "40");
    CHECK_SIZE(needed, 40);
    needed = SENTINEL_SIZE;
    EXPECT_OK(mw_rig_limits(rig, lim, 40, &needed));
    CHECK_SIZE(needed, 40);
    for (i = 0; i < 20; ++i)
        CHECK(lim[2 * i] < lim[2 * i + 1]);
    EXPECT_OK(mw_rig_preset_count(rig, &count));
    CHECK(count >= 6);
    CHECK(mw_rig_preset_name(rig, count) == NULL);
    CHECK(strstr(mw_last_error(), "preset") != NULL);
    needed = SENTINEL_SIZE;
    EXPECT_ERR(mw_rig_preset(rig, "power", 1.0, q, 19, &needed), MW_ERR_BUFFER_TOO_SMALL, "20");
    CHECK_SIZE(needed, 20);
    needed = SENTINEL_SIZE;
    EXPECT_OK(mw_rig_preset(rig, "power", 1.0, q, 20, &needed));
    CHECK_SIZE(needed, 20);
    EXPECT_ERR(mw_rig_preset(rig, "wave", 1.0, q, 20, NULL), MW_ERR_INVALID_ARGUMENT, "capisce");
    EXPECT_ERR(mw_rig_preset(rig, "power", 2.0, q, 20, NULL), MW_ERR_INVALID_ARGUMENT, "[0, 1]");
    EXPECT_ERR(mw_rig_preset(rig, NULL, 1.0, q, 20, NULL), MW_ERR_NULL_POINTER, "name");
    EXPECT_ERR(mw_rig_load(NULL, &rig), MW_ERR_NULL_POINTER, "path");
    join(path, sizeof path, data_dir, "torus.obj");
    {
        MwRig *bad = NULL;
        EXPECT_ERR(mw_rig_load(path, &bad), MW_ERR_PARSE, "rig");
        CHECK(bad == NULL);
    }

    join(path, sizeof path, data_dir, "hand_webxr_right.obj");
    m = LOAD(path, 0);
    if (m == NULL)
        goto done;
    EXPECT_OK(mw_poser_new(m, rig, NULL, &poser));
    if (poser == NULL)
        goto done;
    /* The poser copied the rig: freeing it now is allowed. */
    mw_rig_free(rig);
    rig = NULL;

    /* q = 0: the rest mesh. */
    memset(q, 0, sizeof q);
    EXPECT_OK(mw_poser_pose(poser, q, 20, MW_LIMITS_ERROR, &posed, &rep));
    n = vertex_count(m);
    xyz = copy_vertices(m, &len);
    if (posed != NULL) {
        got = copy_vertices(posed, &len2);
        CHECK_SIZE(len2, len);
        worst = 0;
        for (i = 0; got && i < len; ++i)
            worst = fmax(worst, fabs(got[i] - xyz[i]));
        CHECK_NEAR(worst, 0.0, 1e-12);
        CHECK_SIZE(rep.bound + rep.fixed + rep.free, n);
        CHECK_SIZE(rep.clamped, 0);
        free(got);
        got = NULL;
        mw_mesh_free(posed);
        posed = NULL;
    }

    /* A joint beyond its limit: refused (nothing written), or clamped. */
    q[7] = lim[15] + 0.5;
    EXPECT_ERR(mw_poser_pose(poser, q, 20, MW_LIMITS_ERROR, &untouched, NULL), MW_ERR_INVALID_ARGUMENT, "index");
    CHECK(untouched == SENTINEL_MESH);
    EXPECT_OK(mw_poser_pose(poser, q, 20, MW_LIMITS_CLAMP, &posed, &rep));
    CHECK_SIZE(rep.clamped, 1);
    mw_mesh_free(posed);
    posed = NULL;
    EXPECT_ERR(mw_poser_pose(poser, q, 19, MW_LIMITS_CLAMP, &untouched, NULL), MW_ERR_INVALID_ARGUMENT, "19 joint angles");
    EXPECT_ERR(mw_poser_pose(poser, q, 20, 7, &untouched, NULL), MW_ERR_INVALID_ARGUMENT, "MW_LIMITS_CLAMP");
    EXPECT_ERR(mw_poser_pose(NULL, q, 20, 0, &untouched, NULL), MW_ERR_NULL_POINTER, "poser");
    q[0] = NAN;
    EXPECT_ERR(mw_poser_pose(poser, q, 20, MW_LIMITS_CLAMP, &untouched, NULL), MW_ERR_INVALID_ARGUMENT, "thumb.cmc_abduction");
    CHECK(untouched == SENTINEL_MESH);

    /* A preset: the report's volumes are the meshes' measured volumes. */
    join(path, sizeof path, MW_RIG_DIR, "hand_webxr_right.rig.json");
    EXPECT_OK(mw_rig_load(path, &rig));
    if (rig == NULL)
        goto done;
    EXPECT_OK(mw_rig_preset(rig, "power", 1.0, q, 20, NULL));
    EXPECT_OK(mw_poser_pose(poser, q, 20, MW_LIMITS_ERROR, &posed, &rep));
    if (posed != NULL) {
        EXPECT_OK(mw_mesh_measure(m, &before));
        EXPECT_OK(mw_mesh_measure(posed, &after));
        CHECK_REL(rep.volume_before, before.volume, 1e-12);
        CHECK_REL(rep.volume_after, after.volume, 1e-12);
        CHECK(fabs(rep.volume_after - rep.volume_before) > 1e-6 * before.volume);
        CHECK(rep.iterations >= 1);
    }
done:
    free(xyz);
    mw_mesh_free(posed);
    mw_poser_free(poser);
    mw_rig_free(rig);
    mw_mesh_free(m);
    mw_poser_free(NULL);
    mw_rig_free(NULL);
}

/* A rig path that is no regular file, or no UTF-8: refused at once. */
static void test_rig_files(const char *tmp_dir)
{
    MwRig *rig = (MwRig *)(void *)&g_sentinel_storage;
    char path[4096];

    EXPECT_ERR(mw_rig_load("/dev/zero", &rig), MW_ERR_IO, "not a regular file");
    join(path, sizeof path, tmp_dir, "zero.rig.json");
    if (CHECK(symlink("/dev/zero", path) == 0))
        EXPECT_ERR(mw_rig_load(path, &rig), MW_ERR_IO, "not a regular file");
    EXPECT_ERR(mw_rig_load(tmp_dir, &rig), MW_ERR_IO, "directory");
    join(path, sizeof path, tmp_dir, "latin1.rig.json");
    if (CHECK(write_file(path, "{\n\"format\": \"r\xe9g\"}\n", 19)))
        EXPECT_ERR(mw_rig_load(path, &rig), MW_ERR_PARSE, "line 2: invalid UTF-8 at byte 14");
    CHECK(rig == (MwRig *)(void *)&g_sentinel_storage);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    test_rig(data_dir);
    test_rig_files(tmp_dir);
}
