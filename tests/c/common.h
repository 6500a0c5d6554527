/*
 * common.h: the check machinery and helpers shared by the C ABI tests
 * (tests/c/test_*.c, one program per handle family, each linked with
 * common.c, which holds main()).
 *
 *     test_NAME DATA_DIR
 *
 * DATA_DIR holds the test meshes (softfinger_cable.stl, torus.obj); CMake
 * passes MORPHWATT_TEST_DATA. A program prints one line per failed check and
 * a summary, and exits 0 only when every check passed (2 on a usage error).
 * With MW_TEST_VERBOSE set in the environment it also prints each expected
 * error with its message. Every handle a test makes is freed, so valgrind and
 * LeakSanitizer must report no leaks. Scratch files go to a mkdtemp directory
 * under $TMPDIR (or /tmp) that is removed at the end.
 */
#ifndef MW_TEST_COMMON_H
#define MW_TEST_COMMON_H

#define _POSIX_C_SOURCE 200809L

#include <dirent.h>
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "morphwatt.h"
#include "morphwatt.h" /* twice on purpose: the include guard must make this a no-op */

/* The test program's body (one per test_*.c): runs its tests in order.
   `tmp_dir` is a fresh scratch directory, removed afterwards. */
void mw_test_run(const char *data_dir, const char *tmp_dir);

/* ------------------------------------------------------------------------ */
/* The check machinery: count checks and failures, never stop early.        */

void fail_at(const char *file, int line, const char *fmt, const char *a, const char *b);
void count_check(void);
int check_at(int ok, const char *file, int line, const char *what);
const char *status_name(MwStatus s);
int expect_status_at(MwStatus got, MwStatus want, MwStatus want2, const char *needle, const char *file,
                     int line, const char *expr);
int check_near_at(double got, double want, double tol, const char *file, int line, const char *expr);
int check_size_at(size_t got, size_t want, const char *file, int line, const char *expr);

#define CHECK(cond) check_at((cond) ? 1 : 0, __FILE__, __LINE__, #cond)
#define EXPECT_OK(call) expect_status_at((call), MW_OK, MW_OK, NULL, __FILE__, __LINE__, #call)
#define EXPECT_ERR(call, code, needle) \
    expect_status_at((call), (code), MW_OK, (needle), __FILE__, __LINE__, #call)
#define EXPECT_ERR2(call, code, code2, needle) \
    expect_status_at((call), (code), (code2), (needle), __FILE__, __LINE__, #call)
#define CHECK_NEAR(got, want, tol) check_near_at((got), (want), (tol), __FILE__, __LINE__, #got)
#define CHECK_REL(got, want, rel) check_near_at((got), (want), (rel) * fabs(want), __FILE__, __LINE__, #got)
#define CHECK_SIZE(got, want) check_size_at((size_t)(got), (size_t)(want), __FILE__, __LINE__, #got)

/* ------------------------------------------------------------------------ */
/* Test data.                                                                */

/* Vertex i of the unit cube is (i & 1, (i >> 1) & 1, (i >> 2) & 1). */
extern const double CUBE_XYZ[24];
/* Counter-clockwise seen from outside (right-hand normals point outward). */
extern const uint32_t CUBE_TRI[36];
extern const double CUBE_NORMALS[36];

#define MW_PI 3.14159265358979323846

/* Where an output handle must still point after a failed call. */
extern union mw_sentinel {
    long double ld;
    void *p;
    long long ll;
} g_sentinel_storage;
#define SENTINEL_MESH ((MwMesh *)(void *)&g_sentinel_storage)
#define SENTINEL_SIZE ((size_t)0x5EA5EA5Eu)
#define SENTINEL_DOUBLE (-777.25)
#define SENTINEL_U32 0xDEADBEEFu

/* ------------------------------------------------------------------------ */
/* Helpers.                                                                  */

MwMesh *make_mesh_at(const double *xyz, size_t xyz_len, const uint32_t *tri, size_t tri_len, uint32_t flags,
                     const char *file, int line);
#define MAKE_MESH(xyz, nx, tri, nt, flags) make_mesh_at((xyz), (nx), (tri), (nt), (flags), __FILE__, __LINE__)
MwMesh *load_at(const char *path, uint32_t flags, const char *file, int line);
#define LOAD(path, flags) load_at((path), (flags), __FILE__, __LINE__)
size_t vertex_count(const MwMesh *m);
size_t face_count(const MwMesh *m);
/* The vertices (3 * vertex_count doubles) by the size-query idiom; free() it. */
double *copy_vertices(const MwMesh *m, size_t *len);
uint32_t *copy_faces(const MwMesh *m, size_t *len);
int file_exists(const char *path);
long file_size(const char *path);
int write_file(const char *path, const void *data, size_t len);
void join(char *out, size_t cap, const char *dir, const char *name);
int all_equal(const double *v, size_t n, double x);
void fill(double *v, size_t n, double x);
/* Every field of the report of a closed, manifold, consistently oriented mesh. */
void check_closed_validation(const MwValidation *v, size_t nv, size_t nf, size_t ne, long euler, double volume,
                             int inward);
/* Remove the scratch directory; a left-over save temporary is a failure. */
void remove_tree(const char *dir);

#endif /* MW_TEST_COMMON_H */
