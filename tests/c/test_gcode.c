/*
 * test_gcode.c: MwGcodeEstimate: the time, filament and energy of G-code files.
 */
#include "common.h"

static void test_gcode(const char *dir)
{
    static const char GOOD[] =
        "M201 X10000 Y10000 Z10000 E10000\n"
        "M203 X1000 Y1000 Z1000 E1000\n"
        "M204 P500 R500 T500\n"
        "M205 X0 Y0 Z0 E0\n"
        ";LAYER_CHANGE\n"
        ";Z:0.2\n"
        "M83\n"
        "G1 X100 E5 F6000\n"
        "M999\n";
    static const char BAD[] = "G1 X1 F600\nM104 S-5\n";
    char good[4200], bad[4200], missing[4200];
    MwGcodeEstimate *e = NULL;
    MwGcodeSummary s;
    MwGcodeLayer l;
    join(good, sizeof good, dir, "one_move.gcode");
    join(bad, sizeof bad, dir, "negative_temperature.gcode");
    join(missing, sizeof missing, dir, "missing.gcode");
    if (!CHECK(write_file(good, GOOD, sizeof GOOD - 1)) || !CHECK(write_file(bad, BAD, sizeof BAD - 1)))
        return;
    if (!EXPECT_OK(mw_gcode_estimate(good, NULL, NULL, &e)))
        return;
    if (EXPECT_OK(mw_gcode_summary(e, &s))) {
        CHECK_REL(s.time_s, 1.2, 1e-9);
        CHECK(isnan(s.slicer_time_s));
        CHECK_REL(s.filament_mm, 5.0, 1e-12);
        /* PLA, 1.75 mm: 5 mm x pi 0.875^2 mm^2 x 1.24 mg/mm^3. */
        CHECK_REL(s.mass_g, 5.0 * 3.14159265358979323846 * 0.875 * 0.875 * 1.24e-3, 1e-9);
        CHECK_SIZE(s.layers, 1);
        CHECK(s.unknown_words == 1);
        CHECK(!s.truncated);
        CHECK(s.energy.total > 0.0);
        CHECK_REL(s.energy.total, s.energy.melting + s.energy.heaters + s.energy.motion + s.energy.idle, 1e-12);
    }
    if (EXPECT_OK(mw_gcode_layer(e, 0, &l))) {
        CHECK(l.z == 0.2);
        CHECK_REL(l.time_s, 1.2, 1e-9);
        CHECK_REL(l.filament_mm, 5.0, 1e-12);
        CHECK_REL(l.energy.total, s.energy.total, 1e-9);
    }
    EXPECT_ERR(mw_gcode_layer(e, 1, &l), MW_ERR_INVALID_ARGUMENT, "layer 1 does not exist (there are 1)");
    EXPECT_ERR(mw_gcode_layer(e, 0, NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_gcode_summary(NULL, &s), MW_ERR_NULL_POINTER, "estimate");
    mw_gcode_free(e);
    mw_gcode_free(NULL);
    e = NULL;
    EXPECT_ERR(mw_gcode_estimate(good, "mk3s", "pla", NULL), MW_ERR_NULL_POINTER, "out");
    EXPECT_ERR(mw_gcode_estimate(NULL, NULL, NULL, &e), MW_ERR_NULL_POINTER, "path");
    EXPECT_ERR(mw_gcode_estimate(missing, NULL, NULL, &e), MW_ERR_IO, "missing.gcode");
    EXPECT_ERR(mw_gcode_estimate(bad, NULL, NULL, &e), MW_ERR_PARSE, "line 2");
    EXPECT_ERR(mw_gcode_estimate(good, "no-such-printer", NULL, &e), MW_ERR_INVALID_ARGUMENT, "no-such-printer");
    CHECK(e == NULL);
    remove(good);
    remove(bad);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)data_dir;
    test_gcode(tmp_dir);
}
