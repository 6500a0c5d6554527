/*
 * test_morph.c: MwMorpher: Laplacian and ARAP morphs, setups, reports, and their errors.
 */
#include "common.h"

/* ------------------------------------------------------------------------ */
/* MwMorpher.                                                                */

static void test_morph(const char *data_dir)
{
    char path[4096];
    MwMesh *m, *out_mesh = NULL;
    MwMorpher *mo = NULL;
    MwMorphSettings s;
    MwMorphReport rep;
    MwMorphSetup setup;
    double *xyz, *got, *tgt, e[16];
    uint32_t *fixed, *moved;
    size_t n, len, nf = 0, nm = 0, i, k, needed = SENTINEL_SIZE;
    const double t[3] = {0.25, -0.5, 1.0};
    double worst;

    join(path, sizeof path, data_dir, "torus.obj");
    m = LOAD(path, MW_LOAD_KEEP_VERTICES);
    if (m == NULL)
        return;
    n = vertex_count(m);
    xyz = copy_vertices(m, &len);
    got = malloc(len * sizeof *got);
    tgt = malloc(len * sizeof *tgt);
    fixed = malloc(n * sizeof *fixed);
    moved = malloc(n * sizeof *moved);
    if (!CHECK(xyz && got && tgt && fixed && moved))
        goto done;
    /* fixed: x < -1; moved: x > 1 (the torus spans x in [-1.25, 1.25]). */
    for (i = 0; i < n; ++i) {
        if (xyz[3 * i] < -1.0)
            fixed[nf++] = (uint32_t)i;
        else if (xyz[3 * i] > 1.0)
            moved[nm++] = (uint32_t)i;
    }
    CHECK(nf > 0 && nm > 0);
    EXPECT_OK(mw_morph_settings_default(&s));
    CHECK(s.method == MW_MORPH_ARAP && s.weights == MW_WEIGHTS_COTAN && s.iterations == 10);
    EXPECT_OK(mw_morpher_new(m, &s, fixed, nf, moved, nm, NULL, 0, &mo));
    if (mo == NULL)
        goto done;
    EXPECT_OK(mw_morpher_setup(mo, &setup));
    CHECK_SIZE(setup.vertices, n);
    CHECK_SIZE(setup.moved, nm);
    CHECK_SIZE(setup.unknowns, n - nf - nm);
    CHECK(setup.factor_nnz >= setup.matrix_nnz);

    /* Zero displacement: the identity. */
    for (k = 0; k < nm; ++k)
        memcpy(tgt + 3 * k, xyz + 3 * moved[k], 3 * sizeof *tgt);
    EXPECT_OK(mw_morpher_solve(mo, tgt, 3 * nm, got, len, &needed, &rep));
    CHECK_SIZE(needed, len);
    needed = SENTINEL_SIZE;
    worst = 0;
    for (i = 0; i < len; ++i)
        worst = fmax(worst, fabs(got[i] - xyz[i]));
    CHECK_NEAR(worst, 0.0, 1e-12);
    CHECK(rep.iterations == 10);
    CHECK_NEAR(rep.max_displacement, 0.0, 1e-12);

    /* Moved handles translated: they land exactly; ARAP energy never rises. */
    for (k = 0; k < nm; ++k)
        for (i = 0; i < 3; ++i)
            tgt[3 * k + i] = xyz[3 * moved[k] + i] + t[i];
    EXPECT_OK(mw_morpher_solve(mo, tgt, 3 * nm, got, len, NULL, &rep));
    for (k = 0; k < nm; ++k)
        for (i = 0; i < 3; ++i)
            CHECK_NEAR(got[3 * moved[k] + i], tgt[3 * k + i], 0.0);
    for (k = 0; k < nf; ++k)
        for (i = 0; i < 3; ++i)
            CHECK_NEAR(got[3 * fixed[k] + i], xyz[3 * fixed[k] + i], 0.0);
    CHECK(rep.energy > 0 && rep.arap_energy > 0);
    EXPECT_ERR(mw_morpher_arap_energies(mo, e, 3, &needed), MW_ERR_BUFFER_TOO_SMALL, "10 elements needed");
    CHECK_SIZE(needed, 10);
    EXPECT_OK(mw_morpher_arap_energies(mo, e, 16, &needed));
    for (i = 1; i < 10; ++i)
        CHECK(e[i] <= e[i - 1] * (1 + 1e-12));
    CHECK_NEAR(e[9], rep.arap_energy, 0.0);

    /* The same pose as a new mesh handle. */
    EXPECT_OK(mw_morpher_solve_mesh(mo, tgt, 3 * nm, &out_mesh, NULL));
    if (out_mesh != NULL) {
        double *v2 = copy_vertices(out_mesh, &len);
        CHECK_SIZE(face_count(out_mesh), face_count(m));
        if (v2 != NULL)
            CHECK(memcmp(v2, got, len * sizeof *v2) == 0);
        free(v2);
        mw_mesh_free(out_mesh);
    }

    /* Bad solves write nothing. */
    for (i = 0; i < len; ++i)
        got[i] = SENTINEL_DOUBLE;
    EXPECT_ERR(mw_morpher_solve(mo, tgt, 3 * nm - 1, got, len, NULL, NULL), MW_ERR_INVALID_ARGUMENT, "multiple of 3");
    EXPECT_ERR(mw_morpher_solve(mo, tgt, 3 * nm - 3, got, len, NULL, NULL), MW_ERR_INVALID_ARGUMENT, "targets given");
    EXPECT_ERR(mw_morpher_solve(mo, tgt, 3 * nm, got, len - 1, NULL, NULL), MW_ERR_BUFFER_TOO_SMALL, NULL);
    /* The size query: `needed` gets 3 * vertex_count, before any solve. */
    needed = SENTINEL_SIZE;
    EXPECT_ERR(mw_morpher_solve(mo, tgt, 3 * nm, NULL, 0, &needed, NULL), MW_ERR_BUFFER_TOO_SMALL, NULL);
    CHECK_SIZE(needed, len);
    needed = SENTINEL_SIZE;
    EXPECT_ERR(mw_morpher_solve(mo, tgt, 3 * nm - 1, got, len, &needed, NULL), MW_ERR_INVALID_ARGUMENT, "multiple of 3");
    CHECK_SIZE(needed, SENTINEL_SIZE);
    EXPECT_ERR(mw_morpher_solve(mo, tgt, 3 * nm, NULL, len, NULL, NULL), MW_ERR_NULL_POINTER, "out_xyz");
    EXPECT_ERR(mw_morpher_solve(NULL, tgt, 3 * nm, got, len, NULL, NULL), MW_ERR_NULL_POINTER, "morpher");
    tgt[4] = NAN;
    EXPECT_ERR(mw_morpher_solve(mo, tgt, 3 * nm, got, len, NULL, NULL), MW_ERR_NON_FINITE, "non-finite");
    for (i = 0; i < len; ++i)
        if (got[i] != SENTINEL_DOUBLE)
            break;
    CHECK_SIZE(i, len);

    /* Bad builds. */
    {
        MwMorpher *bad = NULL;
        MwMorphSettings b = s;
        uint32_t big = (uint32_t)n, overlap[2];
        overlap[0] = fixed[0];
        overlap[1] = moved[0];
        EXPECT_ERR(mw_morpher_new(NULL, &s, fixed, nf, moved, nm, NULL, 0, &bad), MW_ERR_NULL_POINTER, "mesh");
        EXPECT_ERR(mw_morpher_new(m, NULL, fixed, nf, moved, nm, NULL, 0, &bad), MW_ERR_NULL_POINTER, "settings");
        EXPECT_ERR(mw_morpher_new(m, &s, fixed, nf, moved, nm, NULL, 0, NULL), MW_ERR_NULL_POINTER, "out");
        EXPECT_ERR(mw_morpher_new(m, &s, NULL, 3, moved, nm, NULL, 0, &bad), MW_ERR_NULL_POINTER, "fixed");
        EXPECT_ERR(mw_morpher_new(m, &s, fixed, nf, moved, nm, NULL, 4, &bad), MW_ERR_NULL_POINTER, "roi");
        EXPECT_ERR(mw_morpher_new(m, &s, &big, 1, moved, nm, NULL, 0, &bad), MW_ERR_INVALID_ARGUMENT, "out of range");
        EXPECT_ERR(mw_morpher_new(m, &s, overlap, 1, overlap, 1, NULL, 0, &bad), MW_ERR_INVALID_ARGUMENT, "both fixed and moved");
        EXPECT_ERR(mw_morpher_new(m, &s, NULL, 0, NULL, 0, NULL, 0, &bad), MW_ERR_INVALID_ARGUMENT, "no fixed or moved");
        b.method = 7;
        EXPECT_ERR(mw_morpher_new(m, &b, fixed, nf, moved, nm, NULL, 0, &bad), MW_ERR_INVALID_ARGUMENT, "settings.method");
        b = s;
        b.weights = 3;
        EXPECT_ERR(mw_morpher_new(m, &b, fixed, nf, moved, nm, NULL, 0, &bad), MW_ERR_INVALID_ARGUMENT, "settings.weights");
        b = s;
        b.soft_weight = NAN;
        EXPECT_ERR(mw_morpher_new(m, &b, fixed, nf, moved, nm, NULL, 0, &bad), MW_ERR_INVALID_ARGUMENT, "soft handle weight");
        b = s;
        b.iterations = 0;
        EXPECT_ERR(mw_morpher_new(m, &b, fixed, nf, moved, nm, NULL, 0, &bad), MW_ERR_INVALID_ARGUMENT, "iteration");
        CHECK(bad == NULL);
        /* Laplacian with uniform weights and soft handles builds and solves. */
        b = s;
        b.method = MW_MORPH_LAPLACIAN;
        b.weights = MW_WEIGHTS_UNIFORM;
        b.soft_weight = 100.0;
        EXPECT_OK(mw_morpher_new(m, &b, fixed, nf, moved, nm, NULL, 0, &bad));
        tgt[4] = xyz[3 * moved[1] + 1] + t[1];
        EXPECT_OK(mw_morpher_solve(bad, tgt, 3 * nm, got, len, NULL, &rep));
        CHECK(rep.iterations == 1 && rep.arap_energy == 0.0);
        EXPECT_OK(mw_morpher_arap_energies(bad, NULL, 0, &needed));
        CHECK_SIZE(needed, 0);
        mw_morpher_free(bad);
    }
    mw_morpher_free(NULL);
done:
    mw_morpher_free(mo);
    mw_mesh_free(m);
    free(xyz);
    free(got);
    free(tgt);
    free(fixed);
    free(moved);
}

#ifndef MW_RIG_DIR
#error "MW_RIG_DIR (the repository's data/rigs) must be defined by the build"
#endif

/* Rigs and posing: the shipped WebXR rig on its mesh. */

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)tmp_dir;
    test_morph(data_dir);
}
