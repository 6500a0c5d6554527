/*
 * test_slice.c: MwSlices and MwToolpaths: layers, loops, masks and infill toolpaths.
 */
#include "common.h"

/* ------------------------------------------------------------------------ */
/* Slices and masks.                                                         */

static void test_slices(const char *data_dir)
{
    MwMesh *cube = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0), *torus;
    MwSliceSettings st = {MW_HEIGHTS_UNIFORM, 0.25, 0, 0, 0};
    MwSlices *s = NULL, *untouched = (MwSlices *)(void *)&g_sentinel_storage;
    MwSlicesSummary sum;
    MwLayerInfo li;
    MwLoopInfo lo;
    MwMaskFrame fr;
    double xy[64], total, band;
    float *px;
    size_t needed, k, i;
    char path[4096];

    if (cube == NULL)
        return;
    /* The defaults: uniform layers at the print settings' default height
       (the unit cube at 0.2: five layers); the adaptive fields are set for a
       caller who switches `heights`. */
    {
        MwSliceSettings d;
        MwPrintSettings ps;
        if (EXPECT_OK(mw_slice_settings_default(&d)) && EXPECT_OK(mw_print_settings_default("pla", &ps))) {
            CHECK(d.heights == MW_HEIGHTS_UNIFORM);
            CHECK_NEAR(d.layer_height, ps.layer_height_mm, 0);
            CHECK(d.min_height > 0 && d.min_height <= d.max_height && d.cusp > 0);
            if (EXPECT_OK(mw_slice(cube, &d, &s))) {
                if (EXPECT_OK(mw_slices_summary(s, &sum)))
                    CHECK_SIZE(sum.layers, 5);
                mw_slices_free(s);
            }
            d.heights = MW_HEIGHTS_ADAPTIVE;
            if (EXPECT_OK(mw_slice(cube, &d, &s)))
                mw_slices_free(s);
            s = NULL;
        }
        EXPECT_ERR(mw_slice_settings_default(NULL), MW_ERR_NULL_POINTER, "out");
    }
    /* Four layers of the unit cube, each a unit square cut at mid-layer. */
    if (EXPECT_OK(mw_slice(cube, &st, &s))) {
        if (EXPECT_OK(mw_slices_summary(s, &sum))) {
            CHECK_SIZE(sum.layers, 4);
            CHECK_SIZE(sum.loops, 4);
            CHECK_SIZE(sum.open_chains, 0);
            CHECK_NEAR(sum.zmin, 0.0, 0);
            CHECK_NEAR(sum.zmax, 1.0, 0);
            CHECK_NEAR(sum.xy_min[0], 0.0, 0);
            CHECK_NEAR(sum.xy_max[1], 1.0, 0);
        }
        for (k = 0; k < 4; ++k) {
            if (!EXPECT_OK(mw_slices_layer(s, k, &li)))
                continue;
            CHECK_NEAR(li.z, 0.125 + 0.25 * (double)k, 1e-15);
            CHECK_NEAR(li.thickness, 0.25, 0);
            CHECK_NEAR(li.h_n, li.z, 1e-15);
            CHECK_NEAR(li.area, 1.0, 1e-12);
            CHECK_SIZE(li.loops, 1);
            CHECK_SIZE(li.holes, 0);
            /* Ask for the size, then copy. */
            needed = SENTINEL_SIZE;
            EXPECT_ERR(mw_slices_loop(s, k, 0, NULL, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, "");
            CHECK_SIZE(needed, 2 * li.points);
            if (EXPECT_OK(mw_slices_loop(s, k, 0, &lo, xy, 64, &needed))) {
                CHECK_SIZE(lo.points, li.points);
                CHECK_NEAR(lo.area, 1.0, 1e-12);
                CHECK_SIZE(lo.depth, 0);
                /* Every point on the square's boundary, and the shoelace area +1. */
                total = 0;
                for (i = 0; i < lo.points; ++i) {
                    const double *a = xy + 2 * i, *b = xy + 2 * ((i + 1) % lo.points);
                    const double x = a[0], y = a[1];
                    CHECK(fmin(fmin(fabs(x), fabs(x - 1)), fmin(fabs(y), fabs(y - 1))) < 1e-15);
                    total += a[0] * b[1] - a[1] * b[0];
                }
                CHECK_NEAR(0.5 * total, 1.0, 1e-12);
            }
        }
        EXPECT_ERR(mw_slices_layer(s, 4, &li), MW_ERR_INVALID_ARGUMENT, "layer 4");
        EXPECT_ERR(mw_slices_loop(s, 0, 1, &lo, xy, 64, NULL), MW_ERR_INVALID_ARGUMENT, "loop 1");
        /* A 16 x 16 coverage mask of the square over its own box is all ones. */
        px = malloc(16 * 16 * sizeof *px);
        if (CHECK(px != NULL)) {
            needed = 0;
            EXPECT_ERR(mw_slices_mask(s, 0, 16, MW_MASK_FRAME_MODEL, MW_MASK_COVERAGE, px, 255, &needed, NULL),
                       MW_ERR_BUFFER_TOO_SMALL, "");
            CHECK_SIZE(needed, 256);
            if (EXPECT_OK(mw_slices_mask(s, 0, 16, MW_MASK_FRAME_MODEL, MW_MASK_COVERAGE, px, 256, &needed, &fr))) {
                CHECK_NEAR(fr.origin[0], 0.0, 1e-15);
                CHECK_NEAR(fr.pixel, 1.0 / 16.0, 1e-15);
                for (i = 0; i < 256; ++i)
                    CHECK_NEAR(px[i], 1.0, 1e-6);
            }
            EXPECT_ERR(mw_slices_mask(s, 0, 0, MW_MASK_FRAME_MODEL, MW_MASK_BINARY, px, 256, NULL, NULL),
                       MW_ERR_INVALID_ARGUMENT, "resolution 0");
            EXPECT_ERR(mw_slices_mask(s, 0, 1u << 20, MW_MASK_FRAME_MODEL, MW_MASK_BINARY, px, 256, NULL, NULL),
                       MW_ERR_INVALID_ARGUMENT, "16384");
            EXPECT_ERR(mw_slices_mask(s, 0, 16, 7, MW_MASK_BINARY, px, 256, NULL, NULL), MW_ERR_INVALID_ARGUMENT,
                       "mask frame = 7");
            EXPECT_ERR(mw_slices_mask(s, 0, 16, MW_MASK_FRAME_LAYER, 9, px, 256, NULL, NULL),
                       MW_ERR_INVALID_ARGUMENT, "mask mode = 9");
            EXPECT_ERR(mw_slices_mask(s, 0, 16, MW_MASK_FRAME_LAYER, MW_MASK_BINARY, NULL, 256, NULL, NULL),
                       MW_ERR_NULL_POINTER, "");
            free(px);
        }
        mw_slices_free(s);
    }
    /* Adaptive: vertical walls allow d_max; the top and bottom faces (n_z = 1)
       limit their layers to the cusp tolerance. */
    st.heights = MW_HEIGHTS_ADAPTIVE;
    st.min_height = 0.05;
    st.max_height = 0.3;
    st.cusp = 0.1;
    if (EXPECT_OK(mw_slice(cube, &st, &s))) {
        total = 0;
        if (EXPECT_OK(mw_slices_summary(s, &sum)))
            for (k = 0; k < sum.layers; ++k)
                if (EXPECT_OK(mw_slices_layer(s, k, &li))) {
                    CHECK(li.thickness >= 0.05 - 1e-12 && li.thickness <= 0.3 + 1e-12);
                    total += li.thickness;
                }
        CHECK_NEAR(total, 1.0, 1e-12);
        if (EXPECT_OK(mw_slices_layer(s, 0, &li)))
            CHECK_NEAR(li.thickness, 0.1, 1e-15);
        if (EXPECT_OK(mw_slices_layer(s, 1, &li)))
            CHECK_NEAR(li.thickness, 0.3, 1e-15);
        mw_slices_free(s);
    }
    /* Bad settings leave *out alone. */
    s = untouched;
    st.max_height = 0.01;
    EXPECT_ERR(mw_slice(cube, &st, &s), MW_ERR_INVALID_ARGUMENT, "below the minimum");
    st.heights = 5;
    EXPECT_ERR(mw_slice(cube, &st, &s), MW_ERR_INVALID_ARGUMENT, "heights = 5");
    st.heights = MW_HEIGHTS_UNIFORM;
    st.layer_height = 0;
    EXPECT_ERR(mw_slice(cube, &st, &s), MW_ERR_INVALID_ARGUMENT, "layer height 0");
    st.layer_height = NAN;
    EXPECT_ERR(mw_slice(cube, &st, &s), MW_ERR_INVALID_ARGUMENT, "positive and finite");
    st.layer_height = 2.0;
    EXPECT_ERR(mw_slice(cube, &st, &s), MW_ERR_INVALID_ARGUMENT, "larger than the model");
    CHECK(s == untouched);
    st.layer_height = 0.25;
    EXPECT_ERR(mw_slice(NULL, &st, &s), MW_ERR_NULL_POINTER, "mesh");
    EXPECT_ERR(mw_slice(cube, NULL, &s), MW_ERR_NULL_POINTER, "settings");
    EXPECT_ERR(mw_slice(cube, &st, NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_slices_summary(NULL, &sum), MW_ERR_NULL_POINTER, "slices");
    EXPECT_ERR(mw_slices_layer(NULL, 0, &li), MW_ERR_NULL_POINTER, "slices");
    mw_slices_free(NULL);
    mw_mesh_free(cube);

    /* The torus: the layer through the middle has an outer loop and a clockwise
       hole; its coverage mask sums to its area within one pixel band of the
       boundary (the pixels the boundary crosses). */
    join(path, sizeof path, data_dir, "torus.obj");
    torus = LOAD(path, 0);
    if (torus == NULL)
        return;
    {
        /* The file's torus has its axis along y: turn it 90 degrees about x,
           (x, y, z) -> (x, -z, y), so the axis is z and layers have a hole. */
        size_t nxyz = 0, ntri = 0;
        double *v = copy_vertices(torus, &nxyz);
        uint32_t *t = copy_faces(torus, &ntri);
        mw_mesh_free(torus);
        torus = NULL;
        if (v != NULL && t != NULL) {
            for (i = 0; i < nxyz; i += 3) {
                const double y = v[i + 1];
                v[i + 1] = -v[i + 2];
                v[i + 2] = y;
            }
            torus = MAKE_MESH(v, nxyz, t, ntri, 0);
        }
        free(v);
        free(t);
        if (torus == NULL)
            return;
    }
    st.layer_height = 0.1;
    if (EXPECT_OK(mw_slice(torus, &st, &s)) && EXPECT_OK(mw_slices_summary(s, &sum))) {
        size_t mid = sum.layers / 2;
        if (EXPECT_OK(mw_slices_layer(s, mid, &li))) {
            double areas = 0, perimeter = 0;
            CHECK_SIZE(li.loops, 2);
            CHECK_SIZE(li.holes, 1);
            for (i = 0; i < li.loops; ++i) {
                double *pts;
                size_t j;
                needed = 0;
                EXPECT_ERR(mw_slices_loop(s, mid, i, &lo, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, "");
                pts = malloc(needed * sizeof *pts);
                if (!CHECK(pts != NULL) || !EXPECT_OK(mw_slices_loop(s, mid, i, &lo, pts, needed, NULL))) {
                    free(pts);
                    continue;
                }
                CHECK((lo.depth == 1) == (lo.area < 0));
                areas += lo.area;
                for (j = 0; j < lo.points; ++j) {
                    const double *a = pts + 2 * j, *b = pts + 2 * ((j + 1) % lo.points);
                    perimeter += hypot(b[0] - a[0], b[1] - a[1]);
                }
                free(pts);
            }
            CHECK_REL(areas, li.area, 1e-12);
            px = malloc(64 * 64 * sizeof *px);
            if (CHECK(px != NULL) &&
                EXPECT_OK(mw_slices_mask(s, mid, 64, MW_MASK_FRAME_LAYER, MW_MASK_COVERAGE, px, 4096, NULL, &fr))) {
                total = 0;
                for (i = 0; i < 4096; ++i) {
                    CHECK(px[i] >= -1e-6f && px[i] <= 1.0f + 1e-6f);
                    total += px[i];
                }
                total *= fr.pixel * fr.pixel;
                /* float pixels: relative rounding about 1e-7 per pixel. */
                CHECK_NEAR(total, li.area, 1e-5 * li.area);
                /* Binary masks err only in pixels the boundary crosses. */
                band = 2.0 * perimeter * fr.pixel * sqrt(2.0);
                if (EXPECT_OK(mw_slices_mask(s, mid, 64, MW_MASK_FRAME_LAYER, MW_MASK_BINARY, px, 4096, NULL, &fr))) {
                    total = 0;
                    for (i = 0; i < 4096; ++i) {
                        CHECK(px[i] == 0.0f || px[i] == 1.0f);
                        total += px[i];
                    }
                    CHECK_NEAR(total * fr.pixel * fr.pixel, li.area, band);
                }
            }
            free(px);
        }
        mw_slices_free(s);
    }
    mw_mesh_free(torus);
}

/* ------------------------------------------------------------------------ */
/* Infill toolpaths.                                                         */

static void test_toolpaths(void)
{
    /* A 20.6 x 20.6 x 2 box in layers of 0.5: one perimeter 0.2 inside (length
       4 (a - w)), lines at 25 % spaced w / 0.25 = 1.6 on the global grid
       y = 1.6 i: i = 1..12 fall inside the infill region [w, a - w], each
       a - 2w long. Offsets run on a 1 um integer grid, on which the box's
       corners and its walls lie, and the lines are clipped in floating
       point, hence the 1e-7 mm tolerances. */
    const double a = 20.6, w = 0.4;
    double xyz[24], xy[64];
    size_t i, k, needed;
    MwMesh *m;
    MwSlices *s = NULL;
    MwToolpaths *t = NULL, *untouched = (MwToolpaths *)(void *)&g_sentinel_storage;
    MwSliceSettings st = {MW_HEIGHTS_UNIFORM, 0.5, 0, 0, 0};
    MwInfillSettings in;
    MwToolpathsSummary sum;
    MwLayerToolpaths lt;

    EXPECT_ERR(mw_infill_settings_default(NULL), MW_ERR_NULL_POINTER, "out");
    if (!EXPECT_OK(mw_infill_settings_default(&in)))
        return;

    CHECK(in.pattern == MW_INFILL_TRIANGLES);
    CHECK_NEAR(in.density, 0.2, 0);
    CHECK_SIZE(in.perimeters, 2);
    for (i = 0; i < 24; ++i)
        xyz[i] = CUBE_XYZ[i] * (i % 3 == 2 ? 2.0 : a);
    m = MAKE_MESH(xyz, 24, CUBE_TRI, 36, 0);
    if (m == NULL || !EXPECT_OK(mw_slice(m, &st, &s))) {
        mw_mesh_free(m);
        return;
    }
    in.pattern = MW_INFILL_LINES;
    in.density = 0.25;
    in.line_width = w;
    in.perimeters = 1;
    if (EXPECT_OK(mw_slices_toolpaths(s, &in, &t))) {
        if (EXPECT_OK(mw_toolpaths_summary(t, &sum))) {
            CHECK_SIZE(sum.layers, 4);
            CHECK_NEAR(sum.spacing, 1.6, 1e-12);
            CHECK_NEAR(sum.infill_length, 4 * 12 * (a - 2 * w), 1e-5);
            CHECK_NEAR(sum.extrusion_length, 4 * (12 * (a - 2 * w) + 4 * (a - w)), 1e-5);
        }
        for (k = 0; k < 4; ++k) {
            if (!EXPECT_OK(mw_toolpaths_layer(t, k, &lt)))
                continue;
            CHECK_SIZE(lt.perimeters, 1);
            CHECK_SIZE(lt.infill, 12);
            CHECK_NEAR(lt.infill_length, 12 * (a - 2 * w), 1e-6);
            CHECK(lt.travel_length > 0);
            /* The perimeter: closed, every point on the square w/2 inside. */
            needed = 0;
            if (EXPECT_OK(mw_toolpaths_path(t, k, 0, xy, 64, &needed))) {
                CHECK_SIZE(needed, 10);
                CHECK(xy[0] == xy[8] && xy[1] == xy[9]);
                for (i = 0; i < needed / 2; ++i) {
                    const double x = xy[2 * i], y = xy[2 * i + 1];
                    CHECK(fmin(fmin(fabs(x - w / 2), fabs(x - (a - w / 2))),
                               fmin(fabs(y - w / 2), fabs(y - (a - w / 2)))) < 1e-7);
                }
            }
            /* An infill segment: two points on a grid line y = 1.6 i. */
            if (EXPECT_OK(mw_toolpaths_path(t, k, 1, xy, 64, &needed))) {
                CHECK_SIZE(needed, 4);
                CHECK_NEAR(xy[1], xy[3], 1e-7);
                CHECK_NEAR(fmod(xy[1] + 1e-9, 1.6), 0.0, 1e-6);
                CHECK_NEAR(fabs(xy[2] - xy[0]), a - 2 * w, 1e-7);
            }
        }
        EXPECT_ERR(mw_toolpaths_path(t, 0, 13, xy, 64, NULL), MW_ERR_INVALID_ARGUMENT, "path 13");
        EXPECT_ERR(mw_toolpaths_path(t, 0, 0, xy, 3, &needed), MW_ERR_BUFFER_TOO_SMALL, "");
        EXPECT_ERR(mw_toolpaths_layer(t, 4, &lt), MW_ERR_INVALID_ARGUMENT, "layer 4");
        mw_toolpaths_free(t);
    }
    /* The defaults work; bad settings leave *out alone. */
    if (EXPECT_OK(mw_slices_toolpaths(s, NULL, &t)))
        mw_toolpaths_free(t);
    t = untouched;
    in.pattern = 9;
    EXPECT_ERR(mw_slices_toolpaths(s, &in, &t), MW_ERR_INVALID_ARGUMENT, "pattern = 9");
    in.pattern = MW_INFILL_GRID;
    in.density = 0;
    EXPECT_ERR(mw_slices_toolpaths(s, &in, &t), MW_ERR_INVALID_ARGUMENT, "density");
    in.density = 0.5;
    in.line_width = -1;
    EXPECT_ERR(mw_slices_toolpaths(s, &in, &t), MW_ERR_INVALID_ARGUMENT, "line_width");
    CHECK(t == untouched);
    EXPECT_ERR(mw_slices_toolpaths(NULL, NULL, &t), MW_ERR_NULL_POINTER, "slices");
    EXPECT_ERR(mw_toolpaths_summary(NULL, &sum), MW_ERR_NULL_POINTER, "toolpaths");
    mw_toolpaths_free(NULL);
    mw_slices_free(s);
    mw_mesh_free(m);
}

/* Closed-form heat-up time of a lumped heater from ambient to `to` at full
   power: C/k ln(P / (P - k (to - ambient))). */

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)tmp_dir;
    test_slices(data_dir);
    test_toolpaths();
}
