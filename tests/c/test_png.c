/*
 * test_png.c: the mask image exports of morphwatt.h (mw_mask_gray,
 * mw_mask_png) from plain C99: the grey levels against the rule computed here,
 * the PNG's structure (signature, chunk CRCs, IHDR, IDAT, IEND) checked byte
 * by byte, its pixels inflated (with zlib, when CMake found it) and compared
 * with the levels, a sliced box's mask against its analytic coverage, and every
 * documented error.
 *
 *     test_png
 *
 * Prints one line per failed check and a summary; exits 0 only when every
 * check passed. Every handle is freed (valgrind and LeakSanitizer run it too).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "morphwatt.h"

#if MW_HAVE_ZLIB
#include <zlib.h>
#endif

static int g_checks;
static int g_failures;

static int check_at(int ok, const char *file, int line, const char *what)
{
    ++g_checks;
    if (!ok) {
        ++g_failures;
        fprintf(stderr, "%s:%d: FAILED: %s\n", file, line, what);
    }
    return ok;
}

#define CHECK(cond) check_at((cond) ? 1 : 0, __FILE__, __LINE__, #cond)

/* `got` must be `want`; an error must leave a message containing `needle`
   (when not NULL), success an empty one. */
static int expect_at(MwStatus got, MwStatus want, const char *needle, const char *file, int line,
                     const char *expr)
{
    const char *msg = mw_last_error();
    int ok = got == want && msg != NULL
             && (want == MW_OK ? msg[0] == '\0' : (msg[0] != '\0' && (needle == NULL || strstr(msg, needle))));
    ++g_checks;
    if (!ok) {
        ++g_failures;
        fprintf(stderr, "%s:%d: FAILED: %s: status %u (want %u), mw_last_error() = \"%s\"%s%s\n", file, line,
                expr, (unsigned)got, (unsigned)want, msg ? msg : "(NULL)", needle ? ", expected " : "",
                needle ? needle : "");
    }
    return ok;
}

#define EXPECT(call, want, needle) expect_at((call), (want), (needle), __FILE__, __LINE__, #call)

/* The grey level rule, computed here independently: the clamped value times
   255 in float, rounded half away from zero. */
static unsigned char level_of(float v)
{
    float c = v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v);
    float s = c * 255.0f;
    return (unsigned char)lroundf(s);
}

static uint32_t be32(const unsigned char *p)
{
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | (uint32_t)p[3];
}

/* CRC-32 of PNG chunks (ISO 3309, as in the PNG specification's annex). */
static uint32_t crc32_of(const unsigned char *p, size_t n)
{
    uint32_t c = 0xffffffffu;
    size_t i;
    int k;
    for (i = 0; i < n; ++i) {
        c ^= p[i];
        for (k = 0; k < 8; ++k)
            c = (c & 1u) ? 0xedb88320u ^ (c >> 1) : c >> 1;
    }
    return c ^ 0xffffffffu;
}

#if MW_HAVE_ZLIB
static int paeth(int a, int b, int c)
{
    int p = a + b - c, pa = abs(p - a), pb = abs(p - b), pc = abs(p - c);
    return (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
}
#endif

/*
 * Check the PNG `png` (`len` bytes) of an n x n mask chunk by chunk; with
 * zlib, inflate its image data, undo the row filters and compare the pixels
 * with `levels`. Returns 1 when every check passed.
 */
static int check_png(const unsigned char *png, size_t len, size_t n, const unsigned char *levels)
{
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    size_t pos = 8, idat_len = 0;
    unsigned char *idat = NULL;
    int ok = 1, chunks = 0, seen_iend = 0, seen_ihdr = 0;

    ok &= CHECK(len > 8 + 25 + 12 && memcmp(png, sig, 8) == 0);
    while (ok && pos + 12 <= len && !seen_iend) {
        uint32_t clen = be32(png + pos);
        const unsigned char *type = png + pos + 4;
        if (!CHECK(clen <= len - pos - 12)) {
            ok = 0;
            break;
        }
        ok &= CHECK(crc32_of(type, 4 + (size_t)clen) == be32(type + 4 + clen));
        if (chunks == 0) {
            const unsigned char *d = type + 4;
            ok &= CHECK(memcmp(type, "IHDR", 4) == 0 && clen == 13);
            ok &= CHECK(be32(d) == n && be32(d + 4) == n);
            /* 8-bit greyscale, deflate, adaptive filtering, not interlaced */
            ok &= CHECK(d[8] == 8 && d[9] == 0 && d[10] == 0 && d[11] == 0 && d[12] == 0);
            seen_ihdr = 1;
        } else if (memcmp(type, "IDAT", 4) == 0) {
            unsigned char *grown = realloc(idat, idat_len + clen + 1);
            if (!CHECK(grown != NULL)) {
                ok = 0;
                break;
            }
            idat = grown;
            memcpy(idat + idat_len, type + 4, clen);
            idat_len += clen;
        } else if (memcmp(type, "IEND", 4) == 0) {
            ok &= CHECK(clen == 0);
            seen_iend = 1;
        }
        ++chunks;
        pos += 12 + (size_t)clen;
    }
    ok &= CHECK(seen_ihdr && seen_iend && idat_len > 0);
    ok &= CHECK(pos == len); /* nothing after IEND */
#if MW_HAVE_ZLIB
    if (ok) {
        uLongf raw_len = (uLongf)(n * (n + 1));
        unsigned char *raw = malloc(raw_len + 1);
        unsigned char *img = malloc(n * n);
        size_t r, i;
        if (CHECK(raw != NULL && img != NULL)
            && CHECK(uncompress(raw, &raw_len, idat, (uLong)idat_len) == Z_OK)
            && CHECK(raw_len == n * (n + 1))) {
            for (r = 0; r < n && ok; ++r) {
                unsigned filter = raw[r * (n + 1)];
                const unsigned char *in = raw + r * (n + 1) + 1;
                unsigned char *line = img + r * n;
                const unsigned char *prev = r ? img + (r - 1) * n : NULL;
                ok &= CHECK(filter <= 4);
                for (i = 0; i < n && ok; ++i) {
                    int a = i ? line[i - 1] : 0, b = prev ? prev[i] : 0, c = (prev && i) ? prev[i - 1] : 0;
                    int pred = filter == 1 ? a : filter == 2 ? b : filter == 3 ? (a + b) / 2
                             : filter == 4 ? paeth(a, b, c) : 0;
                    line[i] = (unsigned char)((in[i] + pred) & 255);
                }
            }
            ok &= CHECK(memcmp(img, levels, n * n) == 0);
        } else {
            ok = 0;
        }
        free(raw);
        free(img);
    }
#else
    (void)levels;
#endif
    free(idat);
    return ok;
}

/* The PNG of `pixels` (n x n) in a new buffer, its size to *out_len; NULL on failure. */
static unsigned char *png_of(const float *pixels, size_t n, size_t *out_len)
{
    size_t needed = 0, again = 0;
    unsigned char *buf;
    if (!EXPECT(mw_mask_png(pixels, n, NULL, 0, &needed), MW_ERR_BUFFER_TOO_SMALL, "buffer"))
        return NULL;
    if (!CHECK(needed > 8))
        return NULL;
    buf = malloc(needed);
    if (!CHECK(buf != NULL))
        return NULL;
    if (!EXPECT(mw_mask_png(pixels, n, buf, needed, &again), MW_OK, NULL) || !CHECK(again == needed)) {
        free(buf);
        return NULL;
    }
    *out_len = needed;
    return buf;
}

static void test_levels(void)
{
    /* 4 x 4: values outside [0, 1], the half 0.5 (127.5 -> 128), 1/255 and
       254/255, a value whose product rounds to a half in float (0.3), and a ramp. */
    float px[16] = {-1.0f, 0.0f, 0.5f, 1.0f / 255.0f, 254.0f / 255.0f, 1.0f, 2.0f, 0.3f,
                    0.1f, 0.2f, 0.25f, 0.75f, 0.9f, 0.99f, 1e-30f, -0.0f};
    unsigned char got[16], want[16], canary[20];
    size_t needed = 0, i, len = 0;
    unsigned char *png;
    int same = 1;

    for (i = 0; i < 16; ++i)
        want[i] = level_of(px[i]);
    CHECK(want[0] == 0 && want[2] == 128 && want[3] == 1 && want[4] == 254 && want[6] == 255);
    if (EXPECT(mw_mask_gray(px, 4, got, 16, &needed), MW_OK, NULL)) {
        CHECK(needed == 16);
        for (i = 0; i < 16; ++i)
            same &= got[i] == want[i];
        CHECK(same);
    }
    /* too small: the size is reported and the buffer left alone */
    memset(canary, 0xab, sizeof canary);
    needed = 0;
    EXPECT(mw_mask_gray(px, 4, canary, 15, &needed), MW_ERR_BUFFER_TOO_SMALL, "16");
    CHECK(needed == 16 && canary[0] == 0xab && canary[14] == 0xab);
    EXPECT(mw_mask_gray(px, 4, NULL, 0, NULL), MW_ERR_BUFFER_TOO_SMALL, NULL);

    png = png_of(px, 4, &len);
    if (png) {
        size_t again_len = 0;
        unsigned char *again = png_of(px, 4, &again_len);
        CHECK(check_png(png, len, 4, want));
        CHECK(again != NULL && again_len == len && memcmp(again, png, len) == 0); /* deterministic */
        free(again);
        needed = 0;
        EXPECT(mw_mask_png(px, 4, canary, len - 1 < sizeof canary ? len - 1 : sizeof canary, &needed),
               MW_ERR_BUFFER_TOO_SMALL, NULL);
        CHECK(needed == len);
        free(png);
    }
    /* a 1 x 1 mask */
    {
        float one = 0.6f;
        unsigned char lv = 0;
        size_t n1 = 0;
        unsigned char *p1;
        EXPECT(mw_mask_gray(&one, 1, &lv, 1, NULL), MW_OK, NULL);
        CHECK(lv == level_of(0.6f) && lv == 153);
        p1 = png_of(&one, 1, &n1);
        if (p1) {
            CHECK(check_png(p1, n1, 1, &lv));
            free(p1);
        }
    }
}

static void test_errors(void)
{
    float px[4] = {0.0f, 0.25f, 0.5f, 1.0f};
    unsigned char buf[256];
    size_t needed = 7;

    EXPECT(mw_mask_gray(NULL, 2, buf, sizeof buf, NULL), MW_ERR_NULL_POINTER, "pixels");
    EXPECT(mw_mask_png(NULL, 2, buf, sizeof buf, NULL), MW_ERR_NULL_POINTER, "pixels");
    EXPECT(mw_mask_gray(px, 0, buf, sizeof buf, &needed), MW_ERR_INVALID_ARGUMENT, "resolution 0");
    CHECK(needed == 7); /* not an undersized buffer: needed is not written */
    EXPECT(mw_mask_png(px, 0, buf, sizeof buf, NULL), MW_ERR_INVALID_ARGUMENT, "resolution 0");
    EXPECT(mw_mask_gray(px, 16385, buf, sizeof buf, NULL), MW_ERR_INVALID_ARGUMENT, "16384");
    EXPECT(mw_mask_png(px, 16385, buf, sizeof buf, NULL), MW_ERR_INVALID_ARGUMENT, "16384");
    EXPECT(mw_mask_gray(px, 2, NULL, 4, NULL), MW_ERR_NULL_POINTER, "buf");
    EXPECT(mw_mask_png(px, 2, NULL, sizeof buf, NULL), MW_ERR_NULL_POINTER, "buf");
    px[3] = NAN;
    EXPECT(mw_mask_gray(px, 2, buf, sizeof buf, NULL), MW_ERR_INVALID_ARGUMENT, "pixel 3 (row 1, column 1)");
    EXPECT(mw_mask_png(px, 2, buf, sizeof buf, NULL), MW_ERR_INVALID_ARGUMENT, "finite");
    px[3] = -INFINITY;
    EXPECT(mw_mask_png(px, 2, buf, sizeof buf, NULL), MW_ERR_INVALID_ARGUMENT, "pixel 3");
    px[3] = 1.0f;
    EXPECT(mw_mask_png(px, 2, buf, sizeof buf, &needed), MW_OK, NULL);
    CHECK(needed > 8 && needed <= sizeof buf);
}

/*
 * A 10 x 6 x 4 mm box sliced 1 mm thick; its 16 x 16 model-frame coverage mask
 * spans a 10 mm square frame (pixel 0.625 mm) centred on the box: 8 full rows
 * of 16 pixels (level 255), one row of 0.8 coverage above and below them
 * (0.5 mm of 0.625: level 204), the rest empty. Its PNG carries those levels.
 */
static void test_sliced_box(void)
{
    static const double xyz[24] = {0, 0, 0, 10, 0, 0, 10, 6, 0, 0, 6, 0, 0, 0, 4, 10, 0, 4, 10, 6, 4, 0, 6, 4};
    static const uint32_t tri[36] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                     1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
    MwMesh *mesh = NULL;
    MwSlices *slices = NULL;
    MwSliceSettings st;
    MwMaskFrame frame;
    float px[256];
    unsigned char levels[256];
    size_t i, full = 0, part = 0, empty = 0, other = 0, len = 0;
    unsigned char *png;

    memset(&st, 0, sizeof st);
    st.heights = MW_HEIGHTS_UNIFORM;
    st.layer_height = 1.0;
    if (!EXPECT(mw_mesh_from_buffers(xyz, 24, tri, 36, 0, &mesh), MW_OK, NULL))
        return;
    if (EXPECT(mw_slice(mesh, &st, &slices), MW_OK, NULL)
        && EXPECT(mw_slices_mask(slices, 2, 16, MW_MASK_FRAME_MODEL, MW_MASK_COVERAGE, px, 256, NULL, &frame),
                  MW_OK, NULL)
        && EXPECT(mw_mask_gray(px, 16, levels, 256, NULL), MW_OK, NULL)) {
        CHECK(fabs(frame.pixel - 0.625) < 1e-12);
        for (i = 0; i < 256; ++i) {
            if (levels[i] == 255)
                ++full;
            else if (levels[i] == 204)
                ++part;
            else if (levels[i] == 0)
                ++empty;
            else
                ++other;
        }
        CHECK(full == 128 && part == 32 && empty == 96 && other == 0);
        CHECK(levels[3 * 16 + 5] == 204 && levels[4 * 16] == 255 && levels[11 * 16 + 15] == 255
              && levels[12 * 16 + 7] == 204 && levels[2 * 16 + 2] == 0 && levels[13 * 16] == 0);
        png = png_of(px, 16, &len);
        if (png) {
            CHECK(check_png(png, len, 16, levels));
            free(png);
        }
    }
    mw_slices_free(slices);
    mw_mesh_free(mesh);
}

int main(void)
{
    if (mw_abi_version() != MW_ABI_VERSION) {
        fprintf(stderr, "test_png: library ABI %u, header %u\n", mw_abi_version(), (unsigned)MW_ABI_VERSION);
        return 1;
    }
    test_levels();
    test_errors();
    test_sliced_box();
#if !MW_HAVE_ZLIB
    printf("test_png: built without zlib: the PNGs' pixels were not inflated (their structure was checked)\n");
#endif
    printf("test_png: %d checks, %d failed\n", g_checks, g_failures);
    return g_failures ? 1 : 0;
}
