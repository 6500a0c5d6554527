/*
 * common.c: the check machinery, helpers and main() of the C ABI tests (see
 * common.h).
 */
#include "common.h"

/* Compile-time checks of the ABI's basic types (C99 has no _Static_assert). */
typedef char mw_assert_status_is_u32[(sizeof(MwStatus) == sizeof(uint32_t)) ? 1 : -1];
typedef char mw_assert_format_is_u32[(sizeof(MwFormat) == sizeof(uint32_t)) ? 1 : -1];
typedef char mw_assert_ok_is_zero[(MW_OK == 0) ? 1 : -1];
typedef char mw_assert_flags_disjoint[((MW_LOAD_KEEP_VERTICES & MW_BUFFERS_WELD) == 0) ? 1 : -1];

/* ------------------------------------------------------------------------ */
/* The check machinery: count checks and failures, never stop early.        */

static int g_checks;
static int g_failures;
static int g_verbose; /* MW_TEST_VERBOSE set: print every expected error message */
static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;

void fail_at(const char *file, int line, const char *fmt, const char *a, const char *b)
{
    pthread_mutex_lock(&g_lock);
    ++g_failures;
    fprintf(stderr, "%s:%d: FAILED: ", file, line);
    fprintf(stderr, fmt, a, b);
    fputc('\n', stderr);
    pthread_mutex_unlock(&g_lock);
}

void count_check(void)
{
    pthread_mutex_lock(&g_lock);
    ++g_checks;
    pthread_mutex_unlock(&g_lock);
}

int check_at(int ok, const char *file, int line, const char *what)
{
    count_check();
    if (!ok)
        fail_at(file, line, "%s%s", what, "");
    return ok;
}


const char *status_name(MwStatus s)
{
    switch (s) {
    case MW_OK: return "MW_OK";
    case MW_ERR_NULL_POINTER: return "MW_ERR_NULL_POINTER";
    case MW_ERR_INVALID_ARGUMENT: return "MW_ERR_INVALID_ARGUMENT";
    case MW_ERR_BUFFER_TOO_SMALL: return "MW_ERR_BUFFER_TOO_SMALL";
    case MW_ERR_IO: return "MW_ERR_IO";
    case MW_ERR_PARSE: return "MW_ERR_PARSE";
    case MW_ERR_UNSUPPORTED_FORMAT: return "MW_ERR_UNSUPPORTED_FORMAT";
    case MW_ERR_NON_FINITE: return "MW_ERR_NON_FINITE";
    case MW_ERR_INDEX_OUT_OF_RANGE: return "MW_ERR_INDEX_OUT_OF_RANGE";
    case MW_ERR_INVALID_MESH: return "MW_ERR_INVALID_MESH";
    case MW_ERR_INTERNAL: return "MW_ERR_INTERNAL";
    case MW_ERR_SINGULAR: return "MW_ERR_SINGULAR";
    case MW_ERR_DEVICE: return "MW_ERR_DEVICE";
    default: return "(unknown status)";
    }
}

/*
 * `got` must be `want` (or `want2` when that is not MW_OK). For MW_OK the
 * thread's mw_last_error() must be ""; for an error it must be non-empty and,
 * when `needle` is not NULL, contain it. The status is evaluated (the call is
 * made) before mw_last_error() is read, as function arguments are.
 */
int expect_status_at(MwStatus got, MwStatus want, MwStatus want2, const char *needle,
                            const char *file, int line, const char *expr)
{
    const char *msg = mw_last_error();
    char detail[1024];
    int ok;

    count_check();
    if (msg == NULL) {
        fail_at(file, line, "%s: mw_last_error() returned NULL%s", expr, "");
        return 0;
    }
    if (got != want && (want2 == MW_OK || got != want2))
        ok = 0;
    else if (got == MW_OK)
        ok = msg[0] == '\0';
    else
        ok = msg[0] != '\0' && (needle == NULL || strstr(msg, needle) != NULL);
    if (!ok) {
        snprintf(detail, sizeof detail, "expected %s%s%s%s%s%s, got %s, mw_last_error() = \"%s\"",
                 status_name(want), want2 != MW_OK ? " or " : "", want2 != MW_OK ? status_name(want2) : "",
                 needle ? " with a message containing \"" : "", needle ? needle : "", needle ? "\"" : "",
                 status_name(got), msg);
        fail_at(file, line, "%s\n    %s", expr, detail);
    } else if (g_verbose && got != MW_OK) {
        pthread_mutex_lock(&g_lock);
        printf("%s:%d: %s -> %s \"%s\"\n", file, line, expr, status_name(got), msg);
        pthread_mutex_unlock(&g_lock);
    }
    return ok;
}


int check_near_at(double got, double want, double tol, const char *file, int line, const char *expr)
{
    char detail[256];
    count_check();
    if (fabs(got - want) <= tol) /* false for NaN */
        return 1;
    snprintf(detail, sizeof detail, "got %.17g, want %.17g (tolerance %.3g)", got, want, tol);
    fail_at(file, line, "%s: %s", expr, detail);
    return 0;
}


int check_size_at(size_t got, size_t want, const char *file, int line, const char *expr)
{
    char detail[128];
    count_check();
    if (got == want)
        return 1;
    snprintf(detail, sizeof detail, "got %zu, want %zu", got, want);
    fail_at(file, line, "%s: %s", expr, detail);
    return 0;
}


/* ------------------------------------------------------------------------ */
/* Test data.                                                                */

/* Vertex i of the unit cube is (i & 1, (i >> 1) & 1, (i >> 2) & 1). */
const double CUBE_XYZ[24] = {
    0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0,
    0, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1,
};
/* Counter-clockwise seen from outside (right-hand normals point outward). */
const uint32_t CUBE_TRI[36] = {
    0, 2, 1, 1, 2, 3, /* z = 0, normal -z */
    4, 5, 6, 5, 7, 6, /* z = 1, normal +z */
    0, 1, 5, 0, 5, 4, /* y = 0, normal -y */
    2, 6, 7, 2, 7, 3, /* y = 1, normal +y */
    0, 4, 6, 0, 6, 2, /* x = 0, normal -x */
    1, 3, 7, 1, 7, 5, /* x = 1, normal +x */
};
const double CUBE_NORMALS[36] = {
    0, 0, -1, 0, 0, -1, 0, 0, 1, 0, 0, 1,
    0, -1, 0, 0, -1, 0, 0, 1, 0, 0, 1, 0,
    -1, 0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0,
};

/* Where an output handle must still point after a failed call. */
union mw_sentinel g_sentinel_storage;
#define SENTINEL_U32 0xDEADBEEFu

MwMesh *make_mesh_at(const double *xyz, size_t xyz_len, const uint32_t *tri, size_t tri_len,
                            uint32_t flags, const char *file, int line)
{
    MwMesh *m = NULL;
    if (!expect_status_at(mw_mesh_from_buffers(xyz, xyz_len, tri, tri_len, flags, &m), MW_OK, MW_OK, NULL,
                          file, line, "mw_mesh_from_buffers"))
        return NULL;
    check_at(m != NULL, file, line, "mw_mesh_from_buffers gave a non-NULL handle");
    return m;
}


MwMesh *load_at(const char *path, uint32_t flags, const char *file, int line)
{
    MwMesh *m = NULL;
    if (!expect_status_at(mw_mesh_load(path, flags, &m), MW_OK, MW_OK, NULL, file, line, path))
        return NULL;
    check_at(m != NULL, file, line, "mw_mesh_load gave a non-NULL handle");
    return m;
}


size_t vertex_count(const MwMesh *m)
{
    size_t n = SENTINEL_SIZE;
    if (!EXPECT_OK(mw_mesh_vertex_count(m, &n)))
        return SENTINEL_SIZE;
    return n;
}

size_t face_count(const MwMesh *m)
{
    size_t n = SENTINEL_SIZE;
    if (!EXPECT_OK(mw_mesh_face_count(m, &n)))
        return SENTINEL_SIZE;
    return n;
}

/* A mesh array copied by the size-query idiom: `copy` with no buffer gives
   the element count (MW_ERR_BUFFER_TOO_SMALL, or MW_OK for an empty mesh),
   then fills a malloc'd buffer of that many `elem`-byte elements. Checked: the
   size query (unless it says too small), the allocation and the copy. `name`
   names the call in a failure. The buffer (free() it) and its count in *len,
   or NULL and 0. */
typedef MwStatus (*mesh_copy_fn)(const MwMesh *m, void *buf, size_t cap, size_t *needed);

static void *copy_array(const MwMesh *m, mesh_copy_fn copy, size_t elem, const char *name, size_t *len)
{
    size_t needed = SENTINEL_SIZE;
    void *buf;
    MwStatus st = copy(m, NULL, 0, &needed);
    *len = 0;
    if (st != MW_ERR_BUFFER_TOO_SMALL /* OK: an empty mesh */
        && !expect_status_at(st, MW_OK, MW_OK, NULL, __FILE__, __LINE__, name))
        return NULL;
    buf = malloc((needed ? needed : 1) * elem);
    if (!CHECK(buf != NULL)
        || !expect_status_at(copy(m, buf, needed, NULL), MW_OK, MW_OK, NULL, __FILE__, __LINE__, name)) {
        free(buf);
        return NULL;
    }
    *len = needed;
    return buf;
}

static MwStatus vertices_into(const MwMesh *m, void *buf, size_t cap, size_t *needed)
{
    return mw_mesh_copy_vertices(m, buf, cap, needed);
}

static MwStatus faces_into(const MwMesh *m, void *buf, size_t cap, size_t *needed)
{
    return mw_mesh_copy_faces(m, buf, cap, needed);
}

/* The vertices (3 * vertex_count doubles) by the size-query idiom; free() it. */
double *copy_vertices(const MwMesh *m, size_t *len)
{
    return copy_array(m, vertices_into, sizeof(double), "mw_mesh_copy_vertices", len);
}

/* The faces (3 * face_count indices) by the size-query idiom; free() it. */
uint32_t *copy_faces(const MwMesh *m, size_t *len)
{
    return copy_array(m, faces_into, sizeof(uint32_t), "mw_mesh_copy_faces", len);
}

int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long)st.st_size : -1;
}

int write_file(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    size_t n;
    if (f == NULL)
        return 0;
    n = len ? fwrite(data, 1, len, f) : 0;
    return (fclose(f) == 0) && n == len;
}

void join(char *out, size_t cap, const char *dir, const char *name)
{
    int n = snprintf(out, cap, "%s/%s", dir, name);
    if (n < 0 || (size_t)n >= cap) {
        fprintf(stderr, "path too long: %s/%s\n", dir, name);
        exit(2);
    }
}

int all_equal(const double *v, size_t n, double x)
{
    size_t i;
    for (i = 0; i < n; ++i)
        if (v[i] != x)
            return 0;
    return 1;
}

void fill(double *v, size_t n, double x)
{
    size_t i;
    for (i = 0; i < n; ++i)
        v[i] = x;
}


/* Every field of the report of a closed, manifold, consistently oriented mesh. */
void check_closed_validation(const MwValidation *v, size_t nv, size_t nf, size_t ne, long euler,
                                    double volume, int inward)
{
    CHECK_SIZE(v->vertices, nv);
    CHECK_SIZE(v->faces, nf);
    CHECK_SIZE(v->non_finite_vertices, 0);
    CHECK_SIZE(v->out_of_range_indices, 0);
    CHECK_SIZE(v->repeated_index_faces, 0);
    CHECK_SIZE(v->degenerate_faces, 0);
    CHECK_SIZE(v->unreferenced_vertices, 0);
    CHECK_SIZE(v->edges, ne);
    CHECK_SIZE(v->boundary_edges, 0);
    CHECK_SIZE(v->non_manifold_edges, 0);
    CHECK_SIZE(v->non_manifold_vertices, 0);
    CHECK_SIZE(v->inconsistent_edges, 0);
    CHECK_SIZE(v->components, 1);
    CHECK(v->euler_characteristic == (int64_t)euler);
    CHECK_NEAR(v->signed_volume, volume, 1e-12);
    CHECK(v->watertight);
    CHECK(v->manifold);
    CHECK(v->consistently_oriented);
    CHECK(v->inward == (inward != 0));
}


/* ------------------------------------------------------------------------ */

/* Remove the scratch directory; a left-over save temporary is a failure. */
void remove_tree(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    char path[4096];

    if (!CHECK(d != NULL))
        return;
    while ((e = readdir(d)) != NULL) {
        size_t len = strlen(e->d_name);
        struct stat st;
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        if (len > 14 && strcmp(e->d_name + len - 14, ".morphwatt-tmp") == 0)
            fail_at(__FILE__, __LINE__, "temporary file %s left in %s", e->d_name, dir);
        join(path, sizeof path, dir, e->d_name);
        if (lstat(path, &st) == 0 && S_ISDIR(st.st_mode))
            remove_tree(path);
        else
            CHECK(unlink(path) == 0);
    }
    closedir(d);
    CHECK(rmdir(dir) == 0);
}


int main(int argc, char **argv)
{
    const char *tmp = getenv("TMPDIR");
    const char *name = argc > 0 ? argv[0] : "test";
    const char *slash = strrchr(name, '/');
    char dir[4096];
    struct stat st;

    if (slash != NULL)
        name = slash + 1;
    if (argc != 2) {
        fprintf(stderr, "usage: %s DATA_DIR  (the directory holding softfinger_cable.stl and torus.obj)\n", name);
        return 2;
    }
    if (stat(argv[1], &st) != 0 || !S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: data directory %s does not exist\n", name, argv[1]);
        return 2;
    }
    g_verbose = getenv("MW_TEST_VERBOSE") != NULL;
    if (tmp == NULL || tmp[0] == '\0')
        tmp = "/tmp";
    join(dir, sizeof dir, tmp, "morphwatt-test-abi-XXXXXX");
    if (mkdtemp(dir) == NULL) {
        perror("mkdtemp");
        return 2;
    }

    mw_test_run(argv[1], dir);
    remove_tree(dir);

    printf("%s: %d checks, %d failed\n", name, g_checks, g_failures);
    return g_failures == 0 ? 0 : 1;
}
