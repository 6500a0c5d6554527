/*
 * test_mesh.c: MwMesh from buffers: counts, copies, validation, measures, welding, every NULL and
 * size error, and the per-thread message with one mesh read by several threads.
 */
#include "common.h"

/* ------------------------------------------------------------------------ */
/* Success paths.                                                            */

static void test_versions(void)
{
    const char *v = mw_version();
    unsigned major = 0, minor = 0, patch = 0;
    CHECK(v != NULL);
    if (v != NULL) {
        CHECK(v[0] != '\0');
        CHECK(sscanf(v, "%u.%u.%u", &major, &minor, &patch) == 3);
        CHECK(mw_version() == v); /* a static string */
    }
    CHECK(mw_abi_version() == MW_ABI_VERSION);
    CHECK(mw_last_error() != NULL);
    printf("morphwatt %s, ABI %u\n", v ? v : "(null)", (unsigned)mw_abi_version());
}

/* Measures of the unit cube [0,1]^3, either orientation. */
static void check_cube_measures(const MwMeasures *m, double volume)
{
    int i;
    CHECK_NEAR(m->area, 6.0, 1e-12);
    CHECK_NEAR(m->volume, volume, 1e-12);
    CHECK(m->centroid_is_volumetric);
    for (i = 0; i < 3; ++i) {
        CHECK_NEAR(m->centroid[i], 0.5, 1e-12);
        CHECK(m->aabb_min[i] == 0.0);
        CHECK(m->aabb_max[i] == 1.0);
        CHECK_NEAR(m->obb_center[i], 0.5, 1e-9);
        CHECK_NEAR(m->obb_extents[i], 1.0, 1e-9);
        CHECK_NEAR(m->cog_ratio[i], 0.5, 1e-12);
        CHECK_NEAR(m->extent_ratio[i], 1.0, 1e-12);
    }
    CHECK_NEAR(m->diagonal, sqrt(3.0), 1e-12);
    CHECK_NEAR(m->obb_volume, 1.0, 1e-9);
    /* The OBB axes are orthonormal and right-handed (axis 0 x axis 1 = axis 2). */
    {
        const double *a = m->obb_axes;
        double c[3];
        int j;
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j)
                CHECK_NEAR(a[3 * i] * a[3 * j] + a[3 * i + 1] * a[3 * j + 1] + a[3 * i + 2] * a[3 * j + 2],
                           i == j ? 1.0 : 0.0, 1e-9);
        c[0] = a[1] * a[5] - a[2] * a[4];
        c[1] = a[2] * a[3] - a[0] * a[5];
        c[2] = a[0] * a[4] - a[1] * a[3];
        for (i = 0; i < 3; ++i)
            CHECK_NEAR(c[i], a[6 + i], 1e-9);
    }
}

static void test_cube(void)
{
    MwMesh *m = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0);
    double v[24], n[36];
    uint32_t f[36];
    size_t needed = SENTINEL_SIZE;
    MwValidation val, val2;
    MwMeasures meas;
    int i;

    if (m == NULL)
        return;
    CHECK_SIZE(vertex_count(m), 8);
    CHECK_SIZE(face_count(m), 12);

    /* Copies with exactly the needed capacity: verbatim input (no weld asked). */
    if (EXPECT_OK(mw_mesh_copy_vertices(m, v, 24, &needed))) {
        CHECK_SIZE(needed, 24);
        CHECK(memcmp(v, CUBE_XYZ, sizeof v) == 0);
    }
    needed = SENTINEL_SIZE;
    if (EXPECT_OK(mw_mesh_copy_faces(m, f, 36, &needed))) {
        CHECK_SIZE(needed, 36);
        CHECK(memcmp(f, CUBE_TRI, sizeof f) == 0);
    }
    needed = SENTINEL_SIZE;
    if (EXPECT_OK(mw_mesh_copy_face_normals(m, n, 36, &needed))) {
        CHECK_SIZE(needed, 36);
        for (i = 0; i < 36; ++i)
            CHECK_NEAR(n[i], CUBE_NORMALS[i], 1e-15);
    }
    /* `needed` is optional. */
    CHECK(EXPECT_OK(mw_mesh_copy_vertices(m, v, 24, NULL)));
    CHECK(EXPECT_OK(mw_mesh_copy_faces(m, f, 36, NULL)));
    CHECK(EXPECT_OK(mw_mesh_copy_face_normals(m, n, 36, NULL)));

    /* A larger buffer: the tail is not touched. */
    {
        double big[30];
        for (i = 0; i < 30; ++i)
            big[i] = SENTINEL_DOUBLE;
        needed = SENTINEL_SIZE;
        if (EXPECT_OK(mw_mesh_copy_vertices(m, big, 30, &needed))) {
            CHECK_SIZE(needed, 24);
            CHECK(memcmp(big, CUBE_XYZ, sizeof CUBE_XYZ) == 0);
            for (i = 24; i < 30; ++i)
                CHECK(big[i] == SENTINEL_DOUBLE);
        }
    }

    if (EXPECT_OK(mw_mesh_validate(m, &val))) {
        check_closed_validation(&val, 8, 12, 18, 2, 1.0, 0);
        /* Computed once per handle: a second call gives the same report. */
        if (EXPECT_OK(mw_mesh_validate(m, &val2)))
            CHECK(memcmp(&val, &val2, offsetof(MwValidation, watertight)) == 0 &&
                  val.watertight == val2.watertight && val.inward == val2.inward);
    }
    if (EXPECT_OK(mw_mesh_measure(m, &meas)))
        check_cube_measures(&meas, 1.0);
    mw_mesh_free(m);
}

static void test_flipped_cube(void)
{
    uint32_t tri[36];
    double n[36];
    MwMesh *m;
    MwValidation val;
    MwMeasures meas;
    int i;

    for (i = 0; i < 12; ++i) {
        tri[3 * i] = CUBE_TRI[3 * i];
        tri[3 * i + 1] = CUBE_TRI[3 * i + 2];
        tri[3 * i + 2] = CUBE_TRI[3 * i + 1];
    }
    m = MAKE_MESH(CUBE_XYZ, 24, tri, 36, 0);
    if (m == NULL)
        return;
    if (EXPECT_OK(mw_mesh_validate(m, &val)))
        check_closed_validation(&val, 8, 12, 18, 2, -1.0, 1);
    if (EXPECT_OK(mw_mesh_measure(m, &meas)))
        check_cube_measures(&meas, -1.0);
    if (EXPECT_OK(mw_mesh_copy_face_normals(m, n, 36, NULL)))
        for (i = 0; i < 36; ++i)
            CHECK_NEAR(n[i], -CUBE_NORMALS[i], 1e-15);
    mw_mesh_free(m);
}

/* The cube as a triangle soup: 36 vertices, triangle k uses 3k, 3k+1, 3k+2. */
static void make_soup(double xyz[108], uint32_t tri[36])
{
    int k, c;
    for (k = 0; k < 36; ++k) {
        for (c = 0; c < 3; ++c)
            xyz[3 * k + c] = CUBE_XYZ[3 * CUBE_TRI[k] + c];
        tri[k] = (uint32_t)k;
    }
}

static void test_weld(void)
{
    double xyz[111];
    uint32_t tri[36];
    MwMesh *m;
    MwValidation val;
    MwMeasures meas;

    make_soup(xyz, tri);

    /* Without the flag the soup stays a soup: 12 separate triangles. */
    m = MAKE_MESH(xyz, 108, tri, 36, 0);
    if (m != NULL) {
        CHECK_SIZE(vertex_count(m), 36);
        CHECK_SIZE(face_count(m), 12);
        if (EXPECT_OK(mw_mesh_validate(m, &val))) {
            CHECK(!val.watertight);
            CHECK(!val.inward);
            CHECK_SIZE(val.boundary_edges, 36);
            CHECK_SIZE(val.edges, 36);
            CHECK_SIZE(val.components, 12);
        }
        mw_mesh_free(m);
    }

    /* Welded: the 8 corners, and every triangle keeps its corner positions. */
    m = MAKE_MESH(xyz, 108, tri, 36, MW_BUFFERS_WELD);
    if (m != NULL) {
        size_t nv = 0, nf = 0;
        double *v;
        uint32_t *f;
        CHECK_SIZE(vertex_count(m), 8);
        CHECK_SIZE(face_count(m), 12);
        v = copy_vertices(m, &nv);
        f = copy_faces(m, &nf);
        if (v && f && CHECK_SIZE(nv, 24) && CHECK_SIZE(nf, 36)) {
            int k, c, same = 1;
            for (k = 0; k < 36; ++k) {
                if (f[k] >= 8) {
                    same = 0;
                    break;
                }
                for (c = 0; c < 3; ++c)
                    same &= v[3 * f[k] + c] == CUBE_XYZ[3 * CUBE_TRI[k] + c];
            }
            CHECK(same);
        }
        free(v);
        free(f);
        if (EXPECT_OK(mw_mesh_validate(m, &val)))
            check_closed_validation(&val, 8, 12, 18, 2, 1.0, 0);
        if (EXPECT_OK(mw_mesh_measure(m, &meas)))
            check_cube_measures(&meas, 1.0);
        mw_mesh_free(m);
    }

    /* -0.0 welds with +0.0, and an unused vertex is dropped by the weld. */
    xyz[0] = -0.0; /* corner 0 of triangle 0 is the origin */
    xyz[108] = 5.0;
    xyz[109] = 5.0;
    xyz[110] = 5.0;
    m = MAKE_MESH(xyz, 111, tri, 36, 0);
    if (m != NULL) {
        CHECK_SIZE(vertex_count(m), 37);
        if (EXPECT_OK(mw_mesh_validate(m, &val)))
            CHECK_SIZE(val.unreferenced_vertices, 1);
        mw_mesh_free(m);
    }
    m = MAKE_MESH(xyz, 111, tri, 36, MW_BUFFERS_WELD);
    if (m != NULL) {
        CHECK_SIZE(vertex_count(m), 8);
        if (EXPECT_OK(mw_mesh_validate(m, &val))) {
            CHECK_SIZE(val.unreferenced_vertices, 0);
            CHECK(val.watertight);
        }
        mw_mesh_free(m);
    }
}

/* Degenerate but valid inputs: an empty mesh and a single open triangle. */
static void test_small_meshes(void)
{
    static const double tri_xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    static const uint32_t tri_idx[3] = {0, 1, 2};
    MwMesh *m;
    MwValidation val;
    MwMeasures meas;
    size_t needed;
    MwStatus st;

    m = MAKE_MESH(NULL, 0, NULL, 0, 0);
    if (m != NULL) {
        CHECK_SIZE(vertex_count(m), 0);
        CHECK_SIZE(face_count(m), 0);
        needed = SENTINEL_SIZE;
        CHECK(EXPECT_OK(mw_mesh_copy_vertices(m, NULL, 0, &needed)) && needed == 0);
        needed = SENTINEL_SIZE;
        CHECK(EXPECT_OK(mw_mesh_copy_faces(m, NULL, 0, &needed)) && needed == 0);
        needed = SENTINEL_SIZE;
        CHECK(EXPECT_OK(mw_mesh_copy_face_normals(m, NULL, 0, &needed)) && needed == 0);
        st = mw_mesh_validate(m, &val);
        if (EXPECT_ERR2(st, MW_OK, MW_ERR_INVALID_MESH, NULL) && st == MW_OK) {
            CHECK_SIZE(val.vertices, 0);
            CHECK_SIZE(val.faces, 0);
        }
        /* "An empty mesh gives zeros" (measure.rs); certainly no panic. */
        st = mw_mesh_measure(m, &meas);
        if (EXPECT_ERR2(st, MW_OK, MW_ERR_INVALID_MESH, NULL) && st == MW_OK) {
            CHECK(meas.area == 0.0);
            CHECK(meas.volume == 0.0);
            CHECK(meas.diagonal == 0.0);
        }
        mw_mesh_free(m);
    }

    /* Vertices without triangles are a valid (unreferenced) point set. */
    m = MAKE_MESH(tri_xyz, 9, NULL, 0, 0);
    if (m != NULL) {
        CHECK_SIZE(vertex_count(m), 3);
        CHECK_SIZE(face_count(m), 0);
        if (EXPECT_OK(mw_mesh_validate(m, &val)))
            CHECK_SIZE(val.unreferenced_vertices, 3);
        mw_mesh_free(m);
    }

    m = MAKE_MESH(tri_xyz, 9, tri_idx, 3, 0);
    if (m != NULL) {
        double n[3];
        if (EXPECT_OK(mw_mesh_validate(m, &val))) {
            CHECK(!val.watertight);
            CHECK(!val.inward);
            CHECK_SIZE(val.edges, 3);
            CHECK_SIZE(val.boundary_edges, 3);
            CHECK(val.euler_characteristic == 1);
        }
        st = mw_mesh_measure(m, &meas);
        if (EXPECT_OK(st)) {
            CHECK_NEAR(meas.area, 0.5, 1e-15);
            CHECK(!meas.centroid_is_volumetric);
            CHECK_NEAR(meas.centroid[0], 1.0 / 3.0, 1e-15);
            CHECK_NEAR(meas.centroid[1], 1.0 / 3.0, 1e-15);
            CHECK_NEAR(meas.centroid[2], 0.0, 1e-15);
            CHECK_NEAR(meas.obb_volume, 0.0, 1e-12);
            CHECK_NEAR(meas.diagonal, sqrt(2.0), 1e-15);
        }
        if (EXPECT_OK(mw_mesh_copy_face_normals(m, n, 3, NULL))) {
            CHECK(n[0] == 0.0 && n[1] == 0.0);
            CHECK_NEAR(n[2], 1.0, 1e-15);
        }
        mw_mesh_free(m);
    }
}

/* ------------------------------------------------------------------------ */
/* Error paths.                                                              */

static void test_null_handles(void)
{
    MwMesh *cube = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0);
    size_t n = SENTINEL_SIZE, needed = SENTINEL_SIZE;
    double d[36];
    uint32_t u[36];
    MwValidation val, val0;
    MwMeasures meas, meas0;
    int i;

    for (i = 0; i < 36; ++i) {
        d[i] = SENTINEL_DOUBLE;
        u[i] = SENTINEL_U32;
    }
    memset(&val, 0xA5, sizeof val);
    memset(&meas, 0xA5, sizeof meas);
    val0 = val;
    meas0 = meas;

    CHECK(EXPECT_ERR(mw_mesh_vertex_count(NULL, &n), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(EXPECT_ERR(mw_mesh_face_count(NULL, &n), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(n == SENTINEL_SIZE);
    CHECK(EXPECT_ERR(mw_mesh_copy_vertices(NULL, d, 36, &needed), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(EXPECT_ERR(mw_mesh_copy_faces(NULL, u, 36, &needed), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(EXPECT_ERR(mw_mesh_copy_face_normals(NULL, d, 36, &needed), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(needed == SENTINEL_SIZE);
    CHECK(EXPECT_ERR(mw_mesh_copy_vertices(NULL, NULL, 0, NULL), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(EXPECT_ERR(mw_mesh_validate(NULL, &val), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(EXPECT_ERR(mw_mesh_measure(NULL, &meas), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(EXPECT_ERR(mw_mesh_save(NULL, "x.stl", MW_FORMAT_AUTO), MW_ERR_NULL_POINTER, "mesh"));
    for (i = 0; i < 36; ++i)
        CHECK(d[i] == SENTINEL_DOUBLE && u[i] == SENTINEL_U32);
    CHECK(memcmp(&val, &val0, sizeof val) == 0);
    CHECK(memcmp(&meas, &meas0, sizeof meas) == 0);

    mw_mesh_free(NULL); /* harmless */

    if (cube != NULL) {
        CHECK(EXPECT_ERR(mw_mesh_vertex_count(cube, NULL), MW_ERR_NULL_POINTER, "out"));
        CHECK(EXPECT_ERR(mw_mesh_face_count(cube, NULL), MW_ERR_NULL_POINTER, "out"));
        CHECK(EXPECT_ERR(mw_mesh_validate(cube, NULL), MW_ERR_NULL_POINTER, "out"));
        CHECK(EXPECT_ERR(mw_mesh_measure(cube, NULL), MW_ERR_NULL_POINTER, "out"));
        /* A NULL buffer with a capacity that would be enough. */
        CHECK(EXPECT_ERR(mw_mesh_copy_vertices(cube, NULL, 24, NULL), MW_ERR_NULL_POINTER, "buf"));
        CHECK(EXPECT_ERR(mw_mesh_copy_faces(cube, NULL, 36, NULL), MW_ERR_NULL_POINTER, "buf"));
        CHECK(EXPECT_ERR(mw_mesh_copy_face_normals(cube, NULL, 36, NULL), MW_ERR_NULL_POINTER, "buf"));
        /* After a successful call the message is cleared. */
        CHECK(EXPECT_OK(mw_mesh_vertex_count(cube, &n)) && n == 8);
        CHECK(mw_last_error()[0] == '\0');
        mw_mesh_free(cube);
    }
}

static void test_buffer_too_small(void)
{
    MwMesh *cube = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0);
    double d[36];
    uint32_t u[36];
    size_t needed;
    int i, untouched;

    if (cube == NULL)
        return;

    /* One element short: the error, *needed, and the buffer unchanged. */
    fill(d, 36, SENTINEL_DOUBLE);
    needed = SENTINEL_SIZE;
    CHECK(EXPECT_ERR(mw_mesh_copy_vertices(cube, d, 23, &needed), MW_ERR_BUFFER_TOO_SMALL, "24"));
    CHECK_SIZE(needed, 24);
    CHECK(all_equal(d, 36, SENTINEL_DOUBLE));
    CHECK(EXPECT_ERR(mw_mesh_copy_vertices(cube, d, 1, NULL), MW_ERR_BUFFER_TOO_SMALL, NULL));
    CHECK(all_equal(d, 36, SENTINEL_DOUBLE));

    for (i = 0; i < 36; ++i)
        u[i] = SENTINEL_U32;
    needed = SENTINEL_SIZE;
    CHECK(EXPECT_ERR(mw_mesh_copy_faces(cube, u, 35, &needed), MW_ERR_BUFFER_TOO_SMALL, "36"));
    CHECK_SIZE(needed, 36);
    for (i = 0, untouched = 1; i < 36; ++i)
        untouched &= u[i] == SENTINEL_U32;
    CHECK(untouched);

    needed = SENTINEL_SIZE;
    CHECK(EXPECT_ERR(mw_mesh_copy_face_normals(cube, d, 35, &needed), MW_ERR_BUFFER_TOO_SMALL, "36"));
    CHECK_SIZE(needed, 36);
    CHECK(all_equal(d, 36, SENTINEL_DOUBLE));
    /* A non-NULL buffer of capacity 0. */
    CHECK(EXPECT_ERR(mw_mesh_copy_face_normals(cube, d, 0, NULL), MW_ERR_BUFFER_TOO_SMALL, NULL));
    CHECK(d[0] == SENTINEL_DOUBLE);

    /* The size query: buf NULL, len 0. */
    needed = SENTINEL_SIZE;
    CHECK(EXPECT_ERR(mw_mesh_copy_vertices(cube, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, NULL));
    CHECK_SIZE(needed, 24);
    needed = SENTINEL_SIZE;
    CHECK(EXPECT_ERR(mw_mesh_copy_faces(cube, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, NULL));
    CHECK_SIZE(needed, 36);
    needed = SENTINEL_SIZE;
    CHECK(EXPECT_ERR(mw_mesh_copy_face_normals(cube, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, NULL));
    CHECK_SIZE(needed, 36);
    /* ... then the copy with what it asked for. */
    {
        size_t nv = 0;
        double *v = copy_vertices(cube, &nv);
        CHECK(v != NULL && nv == 24 && memcmp(v, CUBE_XYZ, sizeof CUBE_XYZ) == 0);
        free(v);
    }

    /* A misaligned buffer (the pointer is never dereferenced by this program). */
    {
        static union {
            double d[40];
            unsigned char b[40 * sizeof(double)];
        } raw;
        double *mis = (double *)(void *)(raw.b + 1);
        CHECK(EXPECT_ERR(mw_mesh_copy_vertices(cube, mis, 24, NULL), MW_ERR_INVALID_ARGUMENT, "misaligned"));
        for (i = 0, untouched = 1; i < 40; ++i)
            untouched &= raw.d[i] == 0.0;
        CHECK(untouched);
    }
    mw_mesh_free(cube);
}

static void test_from_buffers_errors(void)
{
    double xyz[24];
    uint32_t tri[36];
    MwMesh *out;
    int i;

#define EXPECT_FB_ERR(x, nx, t, nt, flags, code, needle)                                        \
    do {                                                                                      \
        out = SENTINEL_MESH;                                                                  \
        CHECK(EXPECT_ERR(mw_mesh_from_buffers((x), (nx), (t), (nt), (flags), &out), (code), (needle))); \
        CHECK(out == SENTINEL_MESH);                                                          \
    } while (0)

    memcpy(xyz, CUBE_XYZ, sizeof xyz);
    memcpy(tri, CUBE_TRI, sizeof tri);

    CHECK(EXPECT_ERR(mw_mesh_from_buffers(xyz, 24, tri, 36, 0, NULL), MW_ERR_NULL_POINTER, "out"));
    EXPECT_FB_ERR(NULL, 24, tri, 36, 0, MW_ERR_NULL_POINTER, "xyz");
    EXPECT_FB_ERR(xyz, 24, NULL, 36, 0, MW_ERR_NULL_POINTER, "tri");

    /* Lengths not a multiple of 3. */
    EXPECT_FB_ERR(xyz, 23, tri, 36, 0, MW_ERR_INVALID_ARGUMENT, "23");
    EXPECT_FB_ERR(xyz, 1, NULL, 0, 0, MW_ERR_INVALID_ARGUMENT, "multiple of 3");
    EXPECT_FB_ERR(xyz, 24, tri, 35, 0, MW_ERR_INVALID_ARGUMENT, "35");
    EXPECT_FB_ERR(xyz, 24, tri, 1, 0, MW_ERR_INVALID_ARGUMENT, "multiple of 3");

    /* Unknown flag bits (MW_LOAD_KEEP_VERTICES is not a buffers flag). */
    EXPECT_FB_ERR(xyz, 24, tri, 36, MW_LOAD_KEEP_VERTICES, MW_ERR_INVALID_ARGUMENT, "flag");
    EXPECT_FB_ERR(xyz, 24, tri, 36, 4, MW_ERR_INVALID_ARGUMENT, "flag");
    EXPECT_FB_ERR(xyz, 24, tri, 36, UINT32_MAX, MW_ERR_INVALID_ARGUMENT, "flag");

    /* Non-finite coordinates: NaN in vertex 1, +inf in vertex 7, -inf in vertex 3. */
    xyz[4] = NAN;
    EXPECT_FB_ERR(xyz, 24, tri, 36, 0, MW_ERR_NON_FINITE, "vertex 1");
    EXPECT_FB_ERR(xyz, 24, tri, 36, MW_BUFFERS_WELD, MW_ERR_NON_FINITE, "vertex 1");
    xyz[4] = CUBE_XYZ[4];
    xyz[23] = INFINITY;
    EXPECT_FB_ERR(xyz, 24, tri, 36, 0, MW_ERR_NON_FINITE, "vertex 7");
    xyz[23] = CUBE_XYZ[23];
    xyz[9] = -INFINITY;
    EXPECT_FB_ERR(xyz, 24, tri, 36, 0, MW_ERR_NON_FINITE, "vertex 3");
    xyz[9] = CUBE_XYZ[9];
    /* Even an unreferenced vertex must be finite. */
    xyz[21] = NAN;
    EXPECT_FB_ERR(xyz, 24, NULL, 0, 0, MW_ERR_NON_FINITE, "vertex 7");
    xyz[21] = CUBE_XYZ[21];

    /* Indices out of range. */
    tri[35] = 8;
    EXPECT_FB_ERR(xyz, 24, tri, 36, 0, MW_ERR_INDEX_OUT_OF_RANGE, "vertex 8");
    EXPECT_FB_ERR(xyz, 24, tri, 36, MW_BUFFERS_WELD, MW_ERR_INDEX_OUT_OF_RANGE, "face 11");
    tri[35] = UINT32_MAX;
    EXPECT_FB_ERR(xyz, 24, tri, 36, 0, MW_ERR_INDEX_OUT_OF_RANGE, "4294967295");
    tri[35] = CUBE_TRI[35];
    EXPECT_FB_ERR(NULL, 0, tri, 36, 0, MW_ERR_INDEX_OUT_OF_RANGE, NULL);

    /* Misaligned buffers. */
    {
        static union {
            double d[30];
            uint32_t u[40];
            unsigned char b[30 * sizeof(double)];
        } raw;
        const double *mx = (const double *)(const void *)(raw.b + 1);
        const uint32_t *mt = (const uint32_t *)(const void *)(raw.b + 1);
        EXPECT_FB_ERR(mx, 24, tri, 36, 0, MW_ERR_INVALID_ARGUMENT, "misaligned");
        EXPECT_FB_ERR(xyz, 24, mt, 36, 0, MW_ERR_INVALID_ARGUMENT, "misaligned");
    }

    /* After all that, a good call still works and clears the message. */
    out = MAKE_MESH(xyz, 24, tri, 36, 0);
    CHECK(mw_last_error()[0] == '\0');
    mw_mesh_free(out);
    for (i = 0; i < 24; ++i)
        CHECK(xyz[i] == CUBE_XYZ[i]); /* the input is not modified */
#undef EXPECT_FB_ERR
}

/* ------------------------------------------------------------------------ */
/* mw_last_error is per thread; a handle may be read by several threads.     */

struct thread_arg {
    const MwMesh *cube;
    int index;
    int ok;
};

static void *thread_main(void *p)
{
    struct thread_arg *a = p;
    int i;
    a->ok = 1;
    /* A fresh thread starts with an empty message. */
    a->ok &= CHECK(mw_last_error()[0] == '\0');
    for (i = 0; i < 20; ++i) {
        MwMeasures meas;
        MwValidation val;
        size_t n = 0;
        a->ok &= EXPECT_OK(mw_mesh_measure(a->cube, &meas));
        a->ok &= CHECK_NEAR(meas.volume, 1.0, 1e-12);
        a->ok &= EXPECT_OK(mw_mesh_validate(a->cube, &val));
        a->ok &= CHECK(val.watertight && val.edges == 18);
        if (a->index % 2) {
            a->ok &= EXPECT_ERR(mw_mesh_vertex_count(a->cube, NULL), MW_ERR_NULL_POINTER, "out");
        } else {
            size_t needed = 0;
            a->ok &= EXPECT_ERR(mw_mesh_copy_faces(a->cube, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, "36");
        }
        a->ok &= EXPECT_OK(mw_mesh_face_count(a->cube, &n));
        a->ok &= CHECK(n == 12);
    }
    /* Leave this thread's message set: it must not leak into other threads. */
    a->ok &= EXPECT_ERR(mw_mesh_face_count(NULL, NULL), MW_ERR_NULL_POINTER, "mesh");
    return NULL;
}

static void test_threads(void)
{
    enum { N = 4 };
    pthread_t t[N];
    struct thread_arg args[N];
    char before[256];
    int i, started = 0;
    MwMesh *cube = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0);

    if (cube == NULL)
        return;
    /* The main thread's message, set before the threads run ... */
    CHECK(EXPECT_ERR(mw_mesh_save(cube, NULL, 0), MW_ERR_NULL_POINTER, "path"));
    snprintf(before, sizeof before, "%s", mw_last_error());
    for (i = 0; i < N; ++i) {
        args[i].cube = cube;
        args[i].index = i;
        args[i].ok = 0;
        if (CHECK(pthread_create(&t[i], NULL, thread_main, &args[i]) == 0))
            ++started;
        else
            break;
    }
    for (i = 0; i < started; ++i) {
        CHECK(pthread_join(t[i], NULL) == 0);
        CHECK(args[i].ok);
    }
    /* ... is still there after they ran (no morphwatt call in between). */
    CHECK(strcmp(mw_last_error(), before) == 0);
    mw_mesh_free(cube);
}

/* Coordinates whose measures overflow f64: an error, never inf or NaN with MW_OK. */
static void test_overflow(void)
{
    static const uint32_t tri[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    double xyz[12] = {0};
    MwMeasures meas, meas0;
    MwValidation val, val0;
    MwMesh *m;

    memset(&meas, 0xA5, sizeof meas);
    memset(&val, 0xA5, sizeof val);
    meas0 = meas;
    val0 = val;
    /* The tetrahedron (0, s e_x, s e_y, s e_z): volume s^3 / 6. */
    xyz[3] = xyz[7] = xyz[11] = 1e50;
    m = MAKE_MESH(xyz, 12, tri, 12, 0);
    if (m != NULL) {
        if (EXPECT_OK(mw_mesh_measure(m, &meas)))
            CHECK_REL(meas.volume, 1e150 / 6.0, 1e-12);
        if (EXPECT_OK(mw_mesh_validate(m, &val)))
            CHECK_REL(val.signed_volume, 1e150 / 6.0, 1e-12);
        mw_mesh_free(m);
    }
    memset(&meas, 0xA5, sizeof meas);
    memset(&val, 0xA5, sizeof val);
    /* s = 1e200: area s^2 and volume s^3 are past f64. */
    xyz[3] = xyz[7] = xyz[11] = 1e200;
    m = MAKE_MESH(xyz, 12, tri, 12, 0);
    if (m != NULL) {
        EXPECT_ERR(mw_mesh_measure(m, &meas), MW_ERR_INVALID_MESH, "overflows");
        EXPECT_ERR(mw_mesh_validate(m, &val), MW_ERR_INVALID_MESH, "signed volume overflows");
        CHECK(memcmp(&meas, &meas0, sizeof meas) == 0);
        CHECK(memcmp(&val, &val0, sizeof val) == 0);
        mw_mesh_free(m);
    }
    /* s = 1e100: the volume (s^3) fits, the area's squared cross products and
       the centroid's moments (s^4) do not. */
    xyz[3] = xyz[7] = xyz[11] = 1e100;
    m = MAKE_MESH(xyz, 12, tri, 12, 0);
    if (m != NULL) {
        EXPECT_ERR(mw_mesh_measure(m, &meas), MW_ERR_INVALID_MESH, "area overflows");
        if (EXPECT_OK(mw_mesh_validate(m, &val)))
            CHECK_REL(val.signed_volume, 1e300 / 6.0, 1e-12);
        mw_mesh_free(m);
    }
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)data_dir;
    (void)tmp_dir;
    test_versions();
    test_cube();
    test_flipped_cube();
    test_weld();
    test_small_meshes();
    test_null_handles();
    test_buffer_too_small();
    test_from_buffers_errors();
    test_threads();
    test_overflow();
}
