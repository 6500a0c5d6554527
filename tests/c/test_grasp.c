/*
 * test_grasp.c: mw_mvee and MwGraspSpace: enclosing ellipsoids and the grasping space of a hand.
 */
#include "common.h"

/* ------------------------------------------------------------------------ */
/* mw_mvee.                                                                  */

/* R = Rz(gz) Ry(gy) Rx(gx), row-major. */
static void rotation_zyx(double gx, double gy, double gz, double r[9])
{
    const double cx = cos(gx), sx = sin(gx), cy = cos(gy), sy = sin(gy), cz = cos(gz), sz = sin(gz);
    r[0] = cz * cy;
    r[1] = cz * sy * sx - sz * cx;
    r[2] = cz * sy * cx + sz * sx;
    r[3] = sz * cy;
    r[4] = sz * sy * sx + cz * cx;
    r[5] = sz * sy * cx - cz * sx;
    r[6] = -sy;
    r[7] = cy * sx;
    r[8] = cy * cx;
}

/* (p - c)^T A (p - c). */
static double ellipsoid_level(const MwEllipsoid *e, const double *p)
{
    double d[3], s = 0;
    int i, k;
    for (i = 0; i < 3; ++i)
        d[i] = p[i] - e->center[i];
    for (i = 0; i < 3; ++i)
        for (k = 0; k < 3; ++k)
            s += d[i] * e->matrix[3 * i + k] * d[k];
    return s;
}

static int ellipsoid_written(const MwEllipsoid *e)
{
    return !all_equal((const double *)e, sizeof *e / sizeof(double), SENTINEL_DOUBLE);
}

#define N_LATTICE 200

static void test_mvee(void)
{
    static const double c[3] = {1, 2, 3}, ax[3] = {3, 2, 1};
    const double golden = MW_PI * (3.0 - sqrt(5.0));
    double *xyz = malloc(3 * N_LATTICE * sizeof *xyz), r[9], det, worst = 0;
    MwEllipsoid e, untouched;
    size_t i;
    int a, b, k;

    if (!CHECK(xyz != NULL))
        return;
    /* A Fibonacci lattice on the unit sphere, mapped onto the ellipsoid
       c + R diag(3, 2, 1) s. */
    rotation_zyx(0.5, -0.4, 0.3, r);
    for (i = 0; i < N_LATTICE; ++i) {
        const double z = 1.0 - (2.0 * (double)i + 1.0) / N_LATTICE, rho = sqrt(1.0 - z * z);
        const double s[3] = {rho * cos(golden * (double)i), rho * sin(golden * (double)i), z};
        for (a = 0; a < 3; ++a) {
            xyz[3 * i + a] = c[a];
            for (k = 0; k < 3; ++k)
                xyz[3 * i + a] += r[3 * a + k] * ax[k] * s[k];
        }
    }
    if (EXPECT_OK(mw_mvee(xyz, N_LATTICE, 1e-12, &e))) {
        for (a = 0; a < 3; ++a) {
            CHECK_NEAR(e.center[a], c[a], 1e-6);
            CHECK_REL(e.semi_axes[a], ax[a], 1e-6);
        }
        CHECK_REL(e.volume, 4.0 / 3.0 * MW_PI * 6.0, 1e-6);
        /* The axis directions are R's columns, up to sign. */
        for (k = 0; k < 3; ++k) {
            double dot = 0;
            for (a = 0; a < 3; ++a)
                dot += e.rotation[3 * a + k] * r[3 * a + k];
            CHECK_NEAR(fabs(dot), 1.0, 1e-6);
        }
        /* A = R diag(1/9, 1/4, 1) R^T, symmetric. */
        for (a = 0; a < 3; ++a)
            for (b = 0; b < 3; ++b) {
                double want = 0;
                for (k = 0; k < 3; ++k)
                    want += r[3 * a + k] * r[3 * b + k] / (ax[k] * ax[k]);
                CHECK_NEAR(e.matrix[3 * a + b], want, 1e-6);
                CHECK(e.matrix[3 * a + b] == e.matrix[3 * b + a]);
            }
        det = e.rotation[0] * (e.rotation[4] * e.rotation[8] - e.rotation[5] * e.rotation[7]) -
              e.rotation[1] * (e.rotation[3] * e.rotation[8] - e.rotation[5] * e.rotation[6]) +
              e.rotation[2] * (e.rotation[3] * e.rotation[7] - e.rotation[4] * e.rotation[6]);
        CHECK_NEAR(det, 1.0, 1e-12);
        for (i = 0; i < N_LATTICE; ++i)
            worst = fmax(worst, ellipsoid_level(&e, xyz + 3 * i));
        CHECK(worst <= 1.0 + 1e-9);
        CHECK(worst >= 1.0 - 1e-6); /* it touches the points */
    }
    /* The default tolerance still encloses every point. */
    if (EXPECT_OK(mw_mvee(xyz, N_LATTICE, 1e-7, &e))) {
        worst = 0;
        for (i = 0; i < N_LATTICE; ++i)
            worst = fmax(worst, ellipsoid_level(&e, xyz + 3 * i));
        CHECK(worst <= 1.0 + 1e-9);
        CHECK(e.volume <= 4.0 / 3.0 * MW_PI * 6.0 * (1 + 1e-7) * (1 + 1e-12));
    }

    /* The corners of a cube of half-edge h (centred at c): a sphere of radius
       sqrt(3) h. */
    {
        const double h = 0.75, rad = sqrt(3.0) * h;
        double cube[24];
        for (i = 0; i < 8; ++i)
            for (a = 0; a < 3; ++a)
                cube[3 * i + a] = c[a] + ((i >> a) & 1 ? h : -h);
        if (EXPECT_OK(mw_mvee(cube, 8, 1e-7, &e))) {
            for (a = 0; a < 3; ++a) {
                CHECK_NEAR(e.center[a], c[a], 1e-6 * h); /* the volume tolerance allows ~sqrt(1e-7) */
                CHECK_REL(e.semi_axes[a], rad, 1e-7);
            }
            CHECK_REL(e.volume, 4.0 / 3.0 * MW_PI * rad * rad * rad, 1e-7);
            for (i = 0; i < 8; ++i)
                CHECK(ellipsoid_level(&e, cube + 3 * i) <= 1.0 + 1e-9);
        }
    }

    /* Bad input: nothing written. */
    fill((double *)&untouched, sizeof untouched / sizeof(double), SENTINEL_DOUBLE);
    e = untouched;
    EXPECT_ERR(mw_mvee(xyz, 3, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "at least 4 points");
    EXPECT_ERR(mw_mvee(xyz, 0, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "at least 4 points");
    EXPECT_ERR(mw_mvee(NULL, 0, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "at least 4 points");
    EXPECT_ERR(mw_mvee(NULL, 10, 1e-7, &e), MW_ERR_NULL_POINTER, "xyz");
    EXPECT_ERR(mw_mvee(xyz, N_LATTICE, 1e-7, NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_mvee(xyz, N_LATTICE, 0.0, &e), MW_ERR_INVALID_ARGUMENT, "tolerance");
    EXPECT_ERR(mw_mvee(xyz, N_LATTICE, -1e-7, &e), MW_ERR_INVALID_ARGUMENT, "tolerance");
    EXPECT_ERR(mw_mvee(xyz, N_LATTICE, NAN, &e), MW_ERR_INVALID_ARGUMENT, "tolerance");
    EXPECT_ERR(mw_mvee(xyz, N_LATTICE, HUGE_VAL, &e), MW_ERR_INVALID_ARGUMENT, "tolerance");
    /* n_points whose 3 * n_points overflows, or whose byte size does: refused
       before xyz is read. */
    EXPECT_ERR(mw_mvee(xyz, SIZE_MAX / 3 + 1, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "too large");
    EXPECT_ERR(mw_mvee(xyz, SIZE_MAX / 24 + 1, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "too large");
    {
        /* Coplanar: the lattice flattened onto z = 3. */
        double *flat = malloc(3 * N_LATTICE * sizeof *flat);
        if (CHECK(flat != NULL)) {
            memcpy(flat, xyz, 3 * N_LATTICE * sizeof *flat);
            for (i = 0; i < N_LATTICE; ++i)
                flat[3 * i + 2] = 3.0;
            EXPECT_ERR(mw_mvee(flat, N_LATTICE, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "coplanar");
            /* Collinear. */
            for (i = 0; i < N_LATTICE; ++i) {
                flat[3 * i + 1] = 2.0 * flat[3 * i];
                flat[3 * i + 2] = -flat[3 * i];
            }
            EXPECT_ERR(mw_mvee(flat, N_LATTICE, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "collinear");
            /* All the same point. */
            for (i = 0; i < 3 * N_LATTICE; ++i)
                flat[i] = 4.0;
            EXPECT_ERR(mw_mvee(flat, N_LATTICE, 1e-7, &e), MW_ERR_INVALID_ARGUMENT, "coincide");
        }
        free(flat);
    }
    xyz[3 * 17 + 1] = NAN;
    EXPECT_ERR(mw_mvee(xyz, N_LATTICE, 1e-7, &e), MW_ERR_NON_FINITE, "vertex 17");
    xyz[3 * 17 + 1] = -HUGE_VAL;
    EXPECT_ERR(mw_mvee(xyz, N_LATTICE, 1e-7, &e), MW_ERR_NON_FINITE, "non-finite");
    CHECK(!ellipsoid_written(&e));
    free(xyz);
}

/* ------------------------------------------------------------------------ */
/* MwGraspSpace: the flexible grasping space of the shipped WebXR hand.     */

#define SENTINEL_SPACE ((MwGraspSpace *)(void *)&g_sentinel_storage)

static void test_grasp_space(const char *data_dir)
{
    char path[4096];
    MwRig *rig = NULL;
    MwMesh *m = NULL, *hull = NULL;
    MwGraspSpace *gs = NULL, *all = NULL, *bad = SENTINEL_SPACE;
    MwGraspSpaceSummary sum, sum_all;
    MwMeasures meas;
    MwValidation val;
    MwEllipsoid e, untouched;
    MwFit fit;
    double *hv = NULL, *pts = NULL;
    size_t len = 0, nv, i, pose = SENTINEL_SIZE;
    int64_t bone = 12345;
    int a;

    memset(&meas, 0, sizeof meas);
    join(path, sizeof path, MW_RIG_DIR, "hand_webxr_right.rig.json");
    EXPECT_OK(mw_rig_load(path, &rig));
    join(path, sizeof path, data_dir, "hand_webxr_right.obj");
    m = LOAD(path, 0);
    if (rig == NULL || m == NULL)
        goto done;

    if (!EXPECT_OK(mw_grasp_space(m, rig, "power", 4, 1e-7, true, &gs)) || !CHECK(gs != NULL))
        goto done;
    if (!EXPECT_OK(mw_grasp_space_summary(gs, &sum)))
        goto done;
    CHECK(sum.volume > 0);
    CHECK(sum.area > 0);
    CHECK_SIZE(sum.ellipsoids, 15 * 5 + 1);
    CHECK_SIZE(sum.poses, 5);

    /* The hull: closed and outward, measured as the summary says. */
    if (EXPECT_OK(mw_grasp_space_hull(gs, &hull)) && CHECK(hull != NULL)) {
        CHECK_SIZE(vertex_count(hull), sum.hull_vertices);
        CHECK_SIZE(face_count(hull), sum.hull_faces);
        if (EXPECT_OK(mw_mesh_measure(hull, &meas))) {
            CHECK_REL(meas.volume, sum.volume, 1e-12);
            CHECK_REL(meas.area, sum.area, 1e-12);
            for (a = 0; a < 3; ++a)
                CHECK_NEAR(meas.centroid[a], sum.centroid[a], 1e-12 * meas.diagonal);
        }
        if (EXPECT_OK(mw_mesh_validate(hull, &val))) {
            CHECK(val.watertight);
            CHECK(val.manifold);
            CHECK(val.consistently_oriented);
            CHECK(!val.inward);
            CHECK_SIZE(val.components, 1);
            CHECK(val.euler_characteristic == 2);
            CHECK_SIZE(val.degenerate_faces, 0);
        }
        hv = copy_vertices(hull, &len);
    }

    /* Ellipsoids: the first (pose 0, bone 0) and the palm's, last. */
    fill((double *)&untouched, sizeof untouched / sizeof(double), SENTINEL_DOUBLE);
    e = untouched;
    if (EXPECT_OK(mw_grasp_space_ellipsoid(gs, 0, &e, &pose, &bone))) {
        CHECK_SIZE(pose, 0);
        CHECK(bone == 0);
        CHECK(e.volume > 0 && e.semi_axes[0] >= e.semi_axes[1] && e.semi_axes[1] >= e.semi_axes[2]);
    }
    e = untouched;
    pose = SENTINEL_SIZE;
    if (EXPECT_OK(mw_grasp_space_ellipsoid(gs, sum.ellipsoids - 1, &e, &pose, &bone))) {
        CHECK(bone == -1);
        CHECK_SIZE(pose, 0);
        CHECK(e.volume > 0 && e.semi_axes[2] > 0);
    }
    /* pose and bone are optional; the last finger ellipsoid is bone 14 of pose 4. */
    EXPECT_OK(mw_grasp_space_ellipsoid(gs, sum.ellipsoids - 2, &e, NULL, NULL));
    EXPECT_OK(mw_grasp_space_ellipsoid(gs, sum.ellipsoids - 2, &e, &pose, &bone));
    CHECK_SIZE(pose, 4);
    CHECK(bone == 14);
    e = untouched;
    pose = SENTINEL_SIZE;
    bone = 12345;
    EXPECT_ERR(mw_grasp_space_ellipsoid(gs, sum.ellipsoids, &e, &pose, &bone), MW_ERR_INVALID_ARGUMENT, "does not exist (there are");
    EXPECT_ERR(mw_grasp_space_ellipsoid(gs, SIZE_MAX, &e, &pose, &bone), MW_ERR_INVALID_ARGUMENT, "76");
    EXPECT_ERR(mw_grasp_space_ellipsoid(NULL, 0, &e, &pose, &bone), MW_ERR_NULL_POINTER, "space");
    EXPECT_ERR(mw_grasp_space_ellipsoid(gs, 0, NULL, &pose, &bone), MW_ERR_NULL_POINTER, "out");
    CHECK(!ellipsoid_written(&e));
    CHECK_SIZE(pose, SENTINEL_SIZE);
    CHECK(bone == 12345);

    /* Fit: the hull's vertices shrunk halfway to the centroid are all inside,
       pushed out to twice their distance all outside. */
    if (hv != NULL && len > 0) {
        nv = len / 3;
        pts = malloc(len * sizeof *pts);
        if (CHECK(pts != NULL)) {
            for (i = 0; i < nv; ++i)
                for (a = 0; a < 3; ++a)
                    pts[3 * i + a] = sum.centroid[a] + 0.5 * (hv[3 * i + a] - sum.centroid[a]);
            if (EXPECT_OK(mw_grasp_space_fit(gs, pts, nv, &fit))) {
                CHECK_SIZE(fit.inside, nv);
                CHECK_SIZE(fit.total, nv);
                CHECK(fit.fraction == 1.0);
                CHECK(fit.max_outside == 0.0);
            }
            for (i = 0; i < nv; ++i)
                for (a = 0; a < 3; ++a)
                    pts[3 * i + a] = sum.centroid[a] + 2.0 * (hv[3 * i + a] - sum.centroid[a]);
            if (EXPECT_OK(mw_grasp_space_fit(gs, pts, nv, &fit))) {
                CHECK_SIZE(fit.inside, 0);
                CHECK_SIZE(fit.total, nv);
                CHECK(fit.fraction == 0.0);
                CHECK(fit.max_outside > 0.0);
                CHECK(fit.max_outside <= meas.diagonal);
            }
            /* The hull's own vertices lie on it: inside (within the tolerance). */
            if (EXPECT_OK(mw_grasp_space_fit(gs, hv, nv, &fit)))
                CHECK_SIZE(fit.inside, nv);
            /* No points. */
            if (EXPECT_OK(mw_grasp_space_fit(gs, NULL, 0, &fit))) {
                CHECK_SIZE(fit.total, 0);
                CHECK(fit.fraction == 0.0);
            }
            {
                MwFit f2 = {SENTINEL_SIZE, SENTINEL_SIZE, SENTINEL_DOUBLE, SENTINEL_DOUBLE};
                pts[3 * 2 + 1] = NAN;
                EXPECT_ERR(mw_grasp_space_fit(gs, pts, nv, &f2), MW_ERR_NON_FINITE, "vertex 2");
                pts[3 * 2 + 1] = HUGE_VAL;
                EXPECT_ERR(mw_grasp_space_fit(gs, pts, nv, &f2), MW_ERR_NON_FINITE, NULL);
                EXPECT_ERR(mw_grasp_space_fit(gs, NULL, 3, &f2), MW_ERR_NULL_POINTER, "xyz");
                EXPECT_ERR(mw_grasp_space_fit(gs, pts, nv, NULL), MW_ERR_NULL_POINTER, "out");
                EXPECT_ERR(mw_grasp_space_fit(NULL, pts, nv, &f2), MW_ERR_NULL_POINTER, "space");
                EXPECT_ERR(mw_grasp_space_fit(gs, pts, SIZE_MAX / 2, &f2), MW_ERR_INVALID_ARGUMENT, "too large");
                CHECK(f2.inside == SENTINEL_SIZE && f2.total == SENTINEL_SIZE && f2.fraction == SENTINEL_DOUBLE &&
                      f2.max_outside == SENTINEL_DOUBLE);
            }
        }
    }

    /* Every preset (NULL): a superset of the power sweep's ellipsoids, so its
       hull holds at least as much. */
    if (EXPECT_OK(mw_grasp_space(m, rig, NULL, 4, 1e-7, true, &all)) && CHECK(all != NULL) &&
        EXPECT_OK(mw_grasp_space_summary(all, &sum_all))) {
        size_t presets = 0;
        EXPECT_OK(mw_rig_preset_count(rig, &presets));
        CHECK(sum_all.volume >= sum.volume * (1 - 1e-12));
        CHECK_SIZE(sum_all.poses, 1 + 4 * presets);
        CHECK_SIZE(sum_all.ellipsoids, 15 * (1 + 4 * presets) + 1);
        /* ... and contains the power hull. */
        if (hv != NULL && len > 0 && EXPECT_OK(mw_grasp_space_fit(all, hv, len / 3, &fit)))
            CHECK_SIZE(fit.inside, len / 3);
    }

    /* Bad calls leave *out alone. */
    EXPECT_ERR(mw_grasp_space(m, rig, "wave", 4, 1e-7, true, &bad), MW_ERR_INVALID_ARGUMENT, "power");
    EXPECT_ERR(mw_grasp_space(m, rig, "wave", 4, 1e-7, true, &bad), MW_ERR_INVALID_ARGUMENT, "wave");
    EXPECT_ERR(mw_grasp_space(m, rig, "power", 4, 0.0, true, &bad), MW_ERR_INVALID_ARGUMENT, "tolerance");
    EXPECT_ERR(mw_grasp_space(m, rig, "power", 4, NAN, false, &bad), MW_ERR_INVALID_ARGUMENT, "tolerance");
    EXPECT_ERR(mw_grasp_space(NULL, rig, "power", 4, 1e-7, true, &bad), MW_ERR_NULL_POINTER, "mesh");
    EXPECT_ERR(mw_grasp_space(m, NULL, "power", 4, 1e-7, true, &bad), MW_ERR_NULL_POINTER, "rig");
    EXPECT_ERR(mw_grasp_space(m, rig, "power", 4, 1e-7, true, NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_grasp_space(m, rig, "\xff", 4, 1e-7, true, &bad), MW_ERR_INVALID_ARGUMENT, "UTF-8");
    CHECK(bad == SENTINEL_SPACE);
    {
        MwGraspSpaceSummary s2;
        MwMesh *h2 = SENTINEL_MESH;
        s2.ellipsoids = SENTINEL_SIZE;
        EXPECT_ERR(mw_grasp_space_summary(NULL, &s2), MW_ERR_NULL_POINTER, "space");
        EXPECT_ERR(mw_grasp_space_summary(gs, NULL), MW_ERR_NULL_POINTER, "out");
        CHECK_SIZE(s2.ellipsoids, SENTINEL_SIZE);
        EXPECT_ERR(mw_grasp_space_hull(NULL, &h2), MW_ERR_NULL_POINTER, "space");
        EXPECT_ERR(mw_grasp_space_hull(gs, NULL), MW_ERR_NULL_POINTER, "out");
        CHECK(h2 == SENTINEL_MESH);
    }
    mw_grasp_space_free(NULL);
done:
    free(hv);
    free(pts);
    mw_mesh_free(hull);
    mw_grasp_space_free(gs);
    mw_grasp_space_free(all);
    mw_mesh_free(m);
    mw_rig_free(rig);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)tmp_dir;
    test_mvee();
    test_grasp_space(data_dir);
}
