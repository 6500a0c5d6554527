/*
 * test_mesh_io.c: MwMesh files: save and reload in every format, save and load errors, and the
 * shared real meshes.
 */
#include "common.h"

/* ------------------------------------------------------------------------ */
/* Saving and reloading.                                                     */

struct save_case {
    const char *name;
    uint32_t format;
    int stl_binary; /* coordinates rounded to f32 */
    int indexed;    /* OFF: vertex array and faces come back as saved (MW_LOAD_KEEP_VERTICES) */
};

/* OBJ is not `indexed` here: its reader renumbers vertices (see test_keep_vertices). */

static const struct save_case SAVE_CASES[] = {
    {"cube.stl", MW_FORMAT_AUTO, 1, 0},
    {"cube.obj", MW_FORMAT_AUTO, 0, 0},
    {"cube.off", MW_FORMAT_AUTO, 0, 1},
    {"CUBE.OFF", MW_FORMAT_AUTO, 0, 1}, /* extensions are case-insensitive */
    {"cube_binary.stl", MW_FORMAT_STL, 1, 0},
    {"cube_ascii.stl", MW_FORMAT_STL_ASCII, 0, 0},
    {"cube_obj.obj", MW_FORMAT_OBJ, 0, 0},
    {"cube_off.off", MW_FORMAT_OFF, 0, 1},
    {"cube_binary.dat", MW_FORMAT_STL, 1, 0}, /* an explicit format needs no extension */
    {"cube_off.txt", MW_FORMAT_OFF, 0, 1},
    {"cube_stl.obj", MW_FORMAT_STL, 1, 0}, /* an explicit format wins over the extension */
};

/* `m` reloaded from `path` has the same triangles, corner by corner. */
static void check_same_geometry(const MwMesh *orig, const MwMesh *back, int rounded_f32, int indexed)
{
    size_t nv0 = 0, nf0 = 0, nv1 = 0, nf1 = 0, k;
    double *v0 = copy_vertices(orig, &nv0), *v1 = copy_vertices(back, &nv1);
    uint32_t *f0 = copy_faces(orig, &nf0), *f1 = copy_faces(back, &nf1);
    int same = 1, c;

    if (v0 && v1 && f0 && f1 && CHECK_SIZE(nf1, nf0)) {
        if (indexed) {
            CHECK(nv1 == nv0 && memcmp(v0, v1, nv0 * sizeof *v0) == 0);
            CHECK(memcmp(f0, f1, nf0 * sizeof *f0) == 0);
        }
        for (k = 0; k < nf0 && same; ++k) {
            if ((size_t)f1[k] * 3 >= nv1) {
                same = 0;
                break;
            }
            for (c = 0; c < 3; ++c) {
                double want = v0[3 * (size_t)f0[k] + c];
                if (rounded_f32)
                    want = (double)(float)want;
                same &= v1[3 * (size_t)f1[k] + c] == want;
            }
        }
        CHECK(same);
    }
    free(v0);
    free(v1);
    free(f0);
    free(f1);
}

static void test_save_reload(const char *dir)
{
    /* A box with coordinates that have no short decimal form, so that OBJ, OFF
       and ASCII STL must write every digit to read back bit for bit. */
    static const double scale[3] = {0.1, 1.0 / 3.0, 2.0 / 7.0};
    static const double offset[3] = {-1000.0 / 7.0, 1.0 / 9.0, 12345.678};
    double odd[24];
    char path[4096];
    MwMesh *cube = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0);
    MwMesh *box;
    double volume_f32 = 1.0;
    size_t i;
    int c;

    for (i = 0; i < 8; ++i)
        for (c = 0; c < 3; ++c)
            odd[3 * i + c] = CUBE_XYZ[3 * i + c] * scale[c] + offset[c];
    /* Binary STL rounds every coordinate to f32 (at z = 12345.678 that moves
       the corners by up to 5e-4), so its volume is that of the rounded box. */
    for (c = 0; c < 3; ++c)
        volume_f32 *= (double)(float)odd[21 + c] - (double)(float)odd[c];
    box = MAKE_MESH(odd, 24, CUBE_TRI, 36, 0);
    if (cube == NULL || box == NULL) {
        mw_mesh_free(cube);
        mw_mesh_free(box);
        return;
    }

    for (i = 0; i < sizeof SAVE_CASES / sizeof SAVE_CASES[0]; ++i) {
        const struct save_case *sc = &SAVE_CASES[i];
        MwMesh *back;
        MwValidation val;
        MwMeasures meas;

        join(path, sizeof path, dir, sc->name);
        if (!EXPECT_OK(mw_mesh_save(cube, path, sc->format)))
            continue;
        CHECK(file_exists(path));
        if (sc->stl_binary)
            CHECK(file_size(path) == 84 + 50 * 12);

        /* Default load: welded (STL has no shared vertices, the others share them). */
        back = LOAD(path, 0);
        if (back != NULL) {
            CHECK_SIZE(vertex_count(back), 8);
            CHECK_SIZE(face_count(back), 12);
            if (EXPECT_OK(mw_mesh_validate(back, &val)))
                check_closed_validation(&val, 8, 12, 18, 2, 1.0, 0);
            if (EXPECT_OK(mw_mesh_measure(back, &meas))) {
                CHECK_NEAR(meas.volume, 1.0, sc->stl_binary ? 1e-6 : 1e-12);
                CHECK_NEAR(meas.area, 6.0, sc->stl_binary ? 1e-6 : 1e-12);
            }
            check_same_geometry(cube, back, 0, 0);
            mw_mesh_free(back);
        }

        /* The odd box, overwriting the cube file (rename over an existing file). */
        if (!EXPECT_OK(mw_mesh_save(box, path, sc->format)))
            continue;
        back = LOAD(path, MW_LOAD_KEEP_VERTICES);
        if (back != NULL) {
            CHECK_SIZE(face_count(back), 12);
            check_same_geometry(box, back, sc->stl_binary, sc->indexed);
            if (EXPECT_OK(mw_mesh_measure(back, &meas)))
                CHECK_REL(meas.volume, sc->stl_binary ? volume_f32 : scale[0] * scale[1] * scale[2], 1e-9);
            mw_mesh_free(back);
        }
    }

    /* A failed save leaves an existing file alone. */
    join(path, sizeof path, dir, "cube.obj");
    if (EXPECT_OK(mw_mesh_save(cube, path, MW_FORMAT_OBJ))) {
        long before = file_size(path);
        MwMesh *back;
        CHECK(EXPECT_ERR(mw_mesh_save(box, path, 99), MW_ERR_UNSUPPORTED_FORMAT, "99"));
        CHECK(file_size(path) == before);
        back = LOAD(path, 0);
        if (back != NULL) {
            MwMeasures meas;
            if (EXPECT_OK(mw_mesh_measure(back, &meas)))
                CHECK_NEAR(meas.volume, 1.0, 1e-12);
            mw_mesh_free(back);
        }
    }
    mw_mesh_free(cube);
    mw_mesh_free(box);
}

static void test_save_errors(const char *dir)
{
    MwMesh *cube = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0);
    char path[4096], sub[4096];

    if (cube == NULL)
        return;
    join(path, sizeof path, dir, "never.stl");
    CHECK(EXPECT_ERR(mw_mesh_save(NULL, path, MW_FORMAT_AUTO), MW_ERR_NULL_POINTER, "mesh"));
    CHECK(!file_exists(path));
    CHECK(EXPECT_ERR(mw_mesh_save(cube, NULL, MW_FORMAT_AUTO), MW_ERR_NULL_POINTER, "path"));
    CHECK(EXPECT_ERR(mw_mesh_save(cube, "", MW_FORMAT_STL), MW_ERR_INVALID_ARGUMENT, "path"));

    /* Unknown or missing extension with MW_FORMAT_AUTO. */
    join(path, sizeof path, dir, "cube.xyz");
    CHECK(EXPECT_ERR(mw_mesh_save(cube, path, MW_FORMAT_AUTO), MW_ERR_UNSUPPORTED_FORMAT, "cube.xyz"));
    CHECK(!file_exists(path));
    join(path, sizeof path, dir, "cube");
    CHECK(EXPECT_ERR(mw_mesh_save(cube, path, MW_FORMAT_AUTO), MW_ERR_UNSUPPORTED_FORMAT, NULL));
    CHECK(!file_exists(path));

    /* Format values that are not an MwFormat. */
    join(path, sizeof path, dir, "never.stl");
    CHECK(EXPECT_ERR(mw_mesh_save(cube, path, 99), MW_ERR_UNSUPPORTED_FORMAT, "99"));
    CHECK(EXPECT_ERR(mw_mesh_save(cube, path, MW_FORMAT_OFF + 1), MW_ERR_UNSUPPORTED_FORMAT, "5"));
    CHECK(EXPECT_ERR(mw_mesh_save(cube, path, UINT32_MAX), MW_ERR_UNSUPPORTED_FORMAT, NULL));
    CHECK(!file_exists(path));

    /* A directory that does not exist. */
    join(path, sizeof path, dir, "no/such/dir/cube.stl");
    CHECK(EXPECT_ERR(mw_mesh_save(cube, path, MW_FORMAT_AUTO), MW_ERR_IO, "no/such/dir"));

    /* The target is a directory: the rename fails, and no temporary is left. */
    join(sub, sizeof sub, dir, "sub.stl");
    if (CHECK(mkdir(sub, 0700) == 0)) {
        join(path, sizeof path, dir, ".sub.stl.morphwatt-tmp");
        CHECK(EXPECT_ERR(mw_mesh_save(cube, sub, MW_FORMAT_AUTO), MW_ERR_IO, "sub.stl"));
        if (!CHECK(!file_exists(path)))
            fprintf(stderr, "    (failed save left its temporary file %s behind)\n", path);
    }
    mw_mesh_free(cube);
}

/*
 * MW_LOAD_KEEP_VERTICES: "keep the file's vertices as they are". The same
 * 5-vertex file as OBJ and as OFF: an unused vertex first, and two records of
 * the position (1,0,0). Kept, both must give the file's 5 vertices in the
 * file's order and the file's indices; welded (default), both give 3.
 */
static void test_keep_vertices(const char *dir)
{
    static const char OBJ[] = "v 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 0 0\nf 2 5 4\nf 2 3 4\n";
    static const char OFF[] = "OFF\n5 2 0\n9 9 9\n0 0 0\n1 0 0\n0 1 0\n1 0 0\n3 1 4 3\n3 1 2 3\n";
    static const double want_xyz[15] = {9, 9, 9, 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0, 0};
    static const uint32_t want_tri[6] = {1, 4, 3, 1, 2, 3};
    const char *names[2] = {"keep.obj", "keep.off"};
    const char *texts[2] = {OBJ, OFF};
    size_t lens[2] = {sizeof OBJ - 1, sizeof OFF - 1};
    char path[4096];
    int i;

    for (i = 0; i < 2; ++i) {
        MwMesh *m;
        join(path, sizeof path, dir, names[i]);
        if (!CHECK(write_file(path, texts[i], lens[i])))
            continue;
        m = LOAD(path, MW_LOAD_KEEP_VERTICES);
        if (m != NULL) {
            size_t nv = 0, nf = 0;
            double *v = copy_vertices(m, &nv);
            uint32_t *f = copy_faces(m, &nf);
            if (!CHECK_SIZE(nv, 15) || !CHECK(memcmp(v, want_xyz, sizeof want_xyz) == 0) ||
                !CHECK_SIZE(nf, 6) || !CHECK(memcmp(f, want_tri, sizeof want_tri) == 0)) {
                size_t k;
                fprintf(stderr, "    %s loaded with MW_LOAD_KEEP_VERTICES: %zu vertices:", names[i], nv / 3);
                for (k = 0; v != NULL && k + 2 < nv; k += 3)
                    fprintf(stderr, " (%g %g %g)", v[k], v[k + 1], v[k + 2]);
                fprintf(stderr, "; faces:");
                for (k = 0; f != NULL && k < nf; ++k)
                    fprintf(stderr, " %u", (unsigned)f[k]);
                fprintf(stderr, "\n    want the file's 5 vertices in file order and faces 1 4 3 1 2 3\n");
            }
            free(v);
            free(f);
            mw_mesh_free(m);
        }
        m = LOAD(path, 0);
        if (m != NULL) {
            CHECK_SIZE(vertex_count(m), 3);
            CHECK_SIZE(face_count(m), 2);
            mw_mesh_free(m);
        }
    }
}

static void test_load_errors(const char *dir, const char *data_dir)
{
    static const char OBJ_BAD_INDEX[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n";
    static const char OBJ_NAN[] = "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n";
    static const char OFF_BAD_INDEX[] = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n";
    static const char OFF_INF[] = "OFF\n3 1 0\n0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n";
    unsigned char garbage[200];
    char path[4096], good[4096];
    MwMesh *out;
    size_t i;

#define EXPECT_LOAD_ERR(p, flags, code, code2, needle)                                      \
    do {                                                                                  \
        out = SENTINEL_MESH;                                                              \
        CHECK(EXPECT_ERR2(mw_mesh_load((p), (flags), &out), (code), (code2), (needle)));  \
        CHECK(out == SENTINEL_MESH);                                                      \
        if (out != SENTINEL_MESH)                                                         \
            mw_mesh_free(out);                                                            \
    } while (0)

    join(good, sizeof good, data_dir, "torus.obj");

    EXPECT_LOAD_ERR(NULL, 0, MW_ERR_NULL_POINTER, MW_OK, "path");
    CHECK(EXPECT_ERR(mw_mesh_load(good, 0, NULL), MW_ERR_NULL_POINTER, "out"));
    EXPECT_LOAD_ERR("", 0, MW_ERR_INVALID_ARGUMENT, MW_OK, "path");

    /* Unknown flag bits (MW_BUFFERS_WELD is not a load flag), on a good file. */
    EXPECT_LOAD_ERR(good, MW_BUFFERS_WELD, MW_ERR_INVALID_ARGUMENT, MW_OK, "flag");
    EXPECT_LOAD_ERR(good, 0x80000000u, MW_ERR_INVALID_ARGUMENT, MW_OK, "flag");

    /* A file that does not exist, and a directory. */
    join(path, sizeof path, dir, "missing.stl");
    EXPECT_LOAD_ERR(path, 0, MW_ERR_IO, MW_OK, "missing.stl");
    EXPECT_LOAD_ERR(dir, 0, MW_ERR_IO, MW_OK, NULL);
    EXPECT_LOAD_ERR(data_dir, MW_LOAD_KEEP_VERTICES, MW_ERR_IO, MW_OK, NULL);

    /* Empty files, whatever their extension. */
    join(path, sizeof path, dir, "empty.stl");
    if (CHECK(write_file(path, "", 0)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_PARSE, MW_OK, "empty");
    join(path, sizeof path, dir, "empty");
    if (CHECK(write_file(path, "", 0)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_PARSE, MW_OK, "empty");

    /* Garbage (binary, with NUL bytes, no valid STL size). */
    for (i = 0; i < sizeof garbage; ++i)
        garbage[i] = (unsigned char)((i * 37u + 11u) % 251u);
    garbage[3] = 0;
    join(path, sizeof path, dir, "garbage.bin");
    if (CHECK(write_file(path, garbage, sizeof garbage)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_UNSUPPORTED_FORMAT, MW_ERR_PARSE, NULL);
    join(path, sizeof path, dir, "garbage.stl");
    if (CHECK(write_file(path, garbage, sizeof garbage)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_UNSUPPORTED_FORMAT, MW_ERR_PARSE, NULL);
    join(path, sizeof path, dir, "garbage.off");
    if (CHECK(write_file(path, garbage, sizeof garbage)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_UNSUPPORTED_FORMAT, MW_ERR_PARSE, NULL);
    join(path, sizeof path, dir, "text.txt");
    if (CHECK(write_file(path, "hello, world\n", 13)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_UNSUPPORTED_FORMAT, MW_ERR_PARSE, NULL);

    /* Malformed files of a known format: PARSE with the line. */
    join(path, sizeof path, dir, "bad_index.obj");
    if (CHECK(write_file(path, OBJ_BAD_INDEX, sizeof OBJ_BAD_INDEX - 1))) {
        EXPECT_LOAD_ERR(path, 0, MW_ERR_PARSE, MW_OK, "line 4");
        EXPECT_LOAD_ERR(path, MW_LOAD_KEEP_VERTICES, MW_ERR_PARSE, MW_OK, "line 4");
    }
    join(path, sizeof path, dir, "nan.obj");
    if (CHECK(write_file(path, OBJ_NAN, sizeof OBJ_NAN - 1)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_PARSE, MW_OK, "line 2");
    join(path, sizeof path, dir, "bad_index.off");
    if (CHECK(write_file(path, OFF_BAD_INDEX, sizeof OFF_BAD_INDEX - 1))) {
        EXPECT_LOAD_ERR(path, 0, MW_ERR_PARSE, MW_OK, "line 6");
        EXPECT_LOAD_ERR(path, MW_LOAD_KEEP_VERTICES, MW_ERR_PARSE, MW_OK, "line 6");
    }
    join(path, sizeof path, dir, "inf.off");
    if (CHECK(write_file(path, OFF_INF, sizeof OFF_INF - 1)))
        EXPECT_LOAD_ERR(path, 0, MW_ERR_PARSE, MW_OK, "line 4");

    /* A binary STL cut short by one byte. */
    {
        MwMesh *cube = MAKE_MESH(CUBE_XYZ, 24, CUBE_TRI, 36, 0);
        join(path, sizeof path, dir, "truncated.stl");
        if (cube != NULL && EXPECT_OK(mw_mesh_save(cube, path, MW_FORMAT_STL)))
            CHECK(truncate(path, 84 + 50 * 12 - 1) == 0);
        EXPECT_LOAD_ERR(path, 0, MW_ERR_PARSE, MW_OK, "byte");
        mw_mesh_free(cube);
    }
#undef EXPECT_LOAD_ERR
}

/* ------------------------------------------------------------------------ */
/* The shared real meshes (figures from the data README, computed by trimesh). */

static void check_real_mesh(const char *dir, const char *name, size_t nv, size_t nf, long euler, double volume,
                            double area, const double lo[3], const double hi[3], double box_tol)
{
    char path[4096];
    MwMesh *m;
    MwValidation val;
    MwMeasures meas;
    int i;

    join(path, sizeof path, dir, name);
    m = LOAD(path, 0);
    if (m == NULL) {
        fprintf(stderr, "    (could not load %s; is MORPHWATT_TEST_DATA right?)\n", path);
        return;
    }
    CHECK_SIZE(vertex_count(m), nv);
    CHECK_SIZE(face_count(m), nf);
    if (EXPECT_OK(mw_mesh_validate(m, &val))) {
        CHECK(val.watertight);
        CHECK(val.manifold);
        CHECK(val.consistently_oriented);
        CHECK(!val.inward);
        CHECK_SIZE(val.boundary_edges, 0);
        CHECK_SIZE(val.components, 1);
        CHECK(val.euler_characteristic == (int64_t)euler);
        CHECK_REL(val.signed_volume, volume, 1e-3);
    }
    if (EXPECT_OK(mw_mesh_measure(m, &meas))) {
        CHECK_REL(meas.volume, volume, 1e-3);
        CHECK_REL(meas.area, area, 1e-3);
        CHECK(meas.centroid_is_volumetric);
        CHECK(meas.obb_volume >= fabs(meas.volume) * (1.0 - 1e-9));
        for (i = 0; i < 3; ++i) {
            CHECK_NEAR(meas.aabb_min[i], lo[i], box_tol);
            CHECK_NEAR(meas.aabb_max[i], hi[i], box_tol);
            CHECK(meas.aabb_min[i] <= meas.centroid[i] && meas.centroid[i] <= meas.aabb_max[i]);
        }
    }
    mw_mesh_free(m);

    /* STL is always welded; this OBJ has no duplicate vertices: same counts. */
    m = LOAD(path, MW_LOAD_KEEP_VERTICES);
    if (m != NULL) {
        CHECK_SIZE(vertex_count(m), nv);
        CHECK_SIZE(face_count(m), nf);
        mw_mesh_free(m);
    }
}

static void test_real_meshes(const char *data_dir, const char *tmp_dir)
{
    static const double finger_lo[3] = {-103.4, 0, 0}, finger_hi[3] = {0, 15, 15};
    static const double torus_lo[3] = {-1.25, -0.25, -1.25}, torus_hi[3] = {1.25, 0.25, 1.25};
    char path[4096], out[4096];
    static const char *const exts[] = {"stl", "obj", "off"};
    MwMesh *m;
    size_t i;

    check_real_mesh(data_dir, "softfinger_cable.stl", 155, 306, 2, 1.851e4, 6163, finger_lo, finger_hi, 0.05);
    check_real_mesh(data_dir, "torus.obj", 2304, 4608, 0, 1.219, 9.837, torus_lo, torus_hi, 1e-3);

    /* The finger through every format: its coordinates are f32 already, so even
       binary STL keeps the volume exactly. */
    join(path, sizeof path, data_dir, "softfinger_cable.stl");
    m = LOAD(path, 0);
    if (m == NULL)
        return;
    for (i = 0; i < sizeof exts / sizeof exts[0]; ++i) {
        MwMeasures a, b;
        MwMesh *back;
        char name[32];
        snprintf(name, sizeof name, "finger.%s", exts[i]);
        join(out, sizeof out, tmp_dir, name);
        if (!EXPECT_OK(mw_mesh_save(m, out, MW_FORMAT_AUTO)))
            continue;
        back = LOAD(out, 0);
        if (back == NULL)
            continue;
        CHECK_SIZE(vertex_count(back), 155);
        CHECK_SIZE(face_count(back), 306);
        if (EXPECT_OK(mw_mesh_measure(m, &a)) && EXPECT_OK(mw_mesh_measure(back, &b))) {
            CHECK_REL(b.volume, a.volume, 1e-12);
            CHECK_REL(b.area, a.area, 1e-12);
        }
        mw_mesh_free(back);
    }
    mw_mesh_free(m);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    test_save_reload(tmp_dir);
    test_save_errors(tmp_dir);
    test_keep_vertices(tmp_dir);
    test_load_errors(tmp_dir, data_dir);
    test_real_meshes(data_dir, tmp_dir);
}
