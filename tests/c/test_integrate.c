/*
 * test_integrate.c: mw_integrate and mw_integrate_windows: power-log energy (Eq 29).
 */
#include "common.h"

static double ramp_energy(double a, double b)
{
    return 100.0 * (b - a) + 10.0 * (b * b - a * a);
}

static void test_integrate(void)
{
    const double t[] = {0.0, 0.5, 1.5, 2.0, 3.7, 5.0, 6.0, 8.0, 9.1, 10.0};
    double p[10];
    const size_t n = sizeof t / sizeof t[0];
    const double bounds[] = {0.0, 2.5, 10.0};
    double out_j[2] = {0.0, 0.0};
    size_t needed = 0;
    MwIntegral r;
    size_t i;

    for (i = 0; i < n; ++i)
        p[i] = 100.0 + 20.0 * t[i];
    memset(&r, 0, sizeof r);
    EXPECT_OK(mw_integrate(t, p, n, 0.0, &r));
    CHECK_NEAR(r.energy_j, 2000.0, 1e-9);
    CHECK_NEAR(r.duration_s, 10.0, 1e-12);
    CHECK_NEAR(r.covered_s, 10.0, 1e-12);
    CHECK_SIZE(r.gaps, 0);

    /* Intervals over 1.5 s (2 -> 3.7 and 6 -> 8) are gaps, left out. */
    EXPECT_OK(mw_integrate(t, p, n, 1.5, &r));
    CHECK_SIZE(r.gaps, 2);
    CHECK_NEAR(r.covered_s, 10.0 - 1.7 - 2.0, 1e-12);
    CHECK_NEAR(r.energy_j, 2000.0 - ramp_energy(2.0, 3.7) - ramp_energy(6.0, 8.0), 1e-9);

    /* An infinite threshold: no gaps at all. */
    EXPECT_OK(mw_integrate(t, p, n, INFINITY, &r));
    CHECK_SIZE(r.gaps, 0);
    CHECK_NEAR(r.energy_j, 2000.0, 1e-9);
    EXPECT_ERR(mw_integrate(t, p, n, NAN, &r), MW_ERR_INVALID_ARGUMENT, "NaN");

    /* Windows cut with linear interpolation; they add up to the total. */
    EXPECT_OK(mw_integrate_windows(t, p, n, bounds, 3, out_j, 2, &needed));
    CHECK_SIZE(needed, 2);
    CHECK_NEAR(out_j[0], ramp_energy(0.0, 2.5), 1e-9);
    CHECK_NEAR(out_j[1], ramp_energy(2.5, 10.0), 1e-9);
    CHECK_NEAR(out_j[0] + out_j[1], 2000.0, 1e-9);
    needed = 0;
    EXPECT_ERR(mw_integrate_windows(t, p, n, bounds, 3, out_j, 1, &needed), MW_ERR_BUFFER_TOO_SMALL, NULL);
    CHECK_SIZE(needed, 2);

    /* Bad input. */
    EXPECT_ERR(mw_integrate(NULL, p, n, 0.0, &r), MW_ERR_NULL_POINTER, "t_s");
    EXPECT_ERR(mw_integrate(t, p, n, 0.0, NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_integrate(t, p, 1, 0.0, &r), MW_ERR_INVALID_ARGUMENT, "at least 2");
    p[4] = NAN;
    EXPECT_ERR(mw_integrate(t, p, n, 0.0, &r), MW_ERR_INVALID_ARGUMENT, "not finite");
    p[4] = 100.0 + 20.0 * t[4];
    {
        const double back[] = {0.0, 2.0, 1.0};
        EXPECT_ERR(mw_integrate(back, p, 3, 0.0, &r), MW_ERR_INVALID_ARGUMENT, "earlier");
    }
    {
        const double bad_bounds[] = {5.0, 1.0};
        EXPECT_ERR(mw_integrate_windows(t, p, n, bad_bounds, 2, out_j, 2, NULL), MW_ERR_INVALID_ARGUMENT, "boundary");
    }
}

/* The G-code estimate: one move from rest to rest (100 mm at 100 mm/s,
 * a = 500 mm/s^2, no jerk) takes 2 v / a + (d - v^2 / a) / v = 1.2 s. */

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)data_dir;
    (void)tmp_dir;
    test_integrate();
}
