/*
 * test_energy.c: The energy model: materials, printers, melting energy and MwEnergyEstimate.
 */
#include "common.h"

static double heat_time(const MwHeater *h, double to, double ambient)
{
    return h->heat_capacity_j_k / h->loss_w_k
           * log(h->max_power_w / (h->max_power_w - h->loss_w_k * (to - ambient)));
}

static void test_energy(void)
{
    /* Eq 27 by hand: PLA, 10 cm^3, 22 C -> 215 C: 0.0124 kg x
       (1800 x 193 + 25000) J/kg = 4617.76 J. */
    MwMaterial mat;
    MwPrinter pr;
    MwPrintSettings ps;
    MwEnergyEstimate *e = NULL, *untouched = (MwEnergyEstimate *)(void *)&g_sentinel_storage;
    MwEnergySummary sum;
    MwEnergyLayer layer;
    double j = 0, xyz[24], lines = 0, t_bed, t_hot;
    const char *text = NULL;
    size_t i;
    MwMesh *m;

    if (EXPECT_OK(mw_material_lookup("PLA", &mat))) {
        CHECK_NEAR(mat.density_kg_m3, 1240, 0);
        CHECK(mat.glass_transition_k < mat.melt_temp_k);
    }
    EXPECT_ERR(mw_material_lookup("wood", &mat), MW_ERR_INVALID_ARGUMENT, "unknown material");
    EXPECT_ERR(mw_material_lookup(NULL, &mat), MW_ERR_NULL_POINTER, "name");
    EXPECT_ERR(mw_material_lookup("", &mat), MW_ERR_INVALID_ARGUMENT, "empty");
    EXPECT_ERR(mw_material_lookup("/nonexistent/m.json", &mat), MW_ERR_IO, "m.json");
    if (EXPECT_OK(mw_melting_energy("pla", 10000.0, 488.15, 295.15, &j)))
        CHECK_REL(j, 4617.76, 1e-12);
    EXPECT_ERR(mw_melting_energy("pla", NAN, 488.15, 295.15, &j), MW_ERR_INVALID_ARGUMENT, "volume");
    EXPECT_ERR(mw_melting_energy("pla", 1.0, -4.0, 295.15, &j), MW_ERR_INVALID_ARGUMENT, "melt_k");
    EXPECT_ERR(mw_melting_energy("pla", 1.0, 250.0, 295.15, &j), MW_ERR_INVALID_ARGUMENT, "below ambient");
    EXPECT_ERR(mw_melting_energy("pla", 1.0, 488.15, 295.15, NULL), MW_ERR_NULL_POINTER, "out_j");

    if (!EXPECT_OK(mw_printer_lookup("cr10", &pr)))
        return;
    CHECK(pr.kinematics == MW_KINEMATICS_BED_SLINGER && pr.enclosed == 0);
    CHECK_NEAR(pr.bed_size_mm[0], 300, 0);
    EXPECT_ERR(mw_printer_lookup("ender", &pr), MW_ERR_INVALID_ARGUMENT, "mk3s");
    EXPECT_OK(mw_printer_lookup("corexy", &pr));
    CHECK(pr.kinematics == MW_KINEMATICS_COREXY && pr.enclosed == 1);
    if (!EXPECT_OK(mw_printer_lookup("mk3s", &pr)))
        return;

    /* A solid 20 x 20 x 10 box in PLA: 100 % lines and 2 perimeters fill it. */
    if (!EXPECT_OK(mw_print_settings_default("pla", &ps)))
        return;
    CHECK_NEAR(ps.layer_height_mm, 0.2, 0);
    ps.infill.pattern = MW_INFILL_LINES;
    ps.infill.density = 1.0;
    for (i = 0; i < 24; ++i)
        xyz[i] = CUBE_XYZ[i] * (i % 3 == 2 ? 10.0 : 20.0);
    m = MAKE_MESH(xyz, 24, CUBE_TRI, 36, 0);
    if (m == NULL)
        return;
    if (EXPECT_OK(mw_energy_estimate(m, "pla", "mk3s", &ps, &e))) {
        if (EXPECT_OK(mw_energy_summary(e, &sum))) {
            CHECK_SIZE(sum.layers, 50);
            /* Within 5 % of the box: PrusaSlicer 2.5 deposits 4051 mm^3 in this
               box at 100 % rectilinear (its G-code, skirt included; +1.3 %),
               the model its beads, joints and skirt. */
            CHECK_NEAR(sum.volume_mm3, 4000.0, 0.05 * 4000.0);
            CHECK_REL(sum.mass_g, sum.volume_mm3 * 1.24e-3, 1e-12);
            CHECK_REL(sum.energy.total,
                      sum.energy.melting + sum.energy.heaters + sum.energy.motion + sum.energy.idle, 1e-12);
            CHECK_REL(sum.energy.heaters, sum.energy.heat_up + sum.energy.bed + sum.energy.hot_end, 1e-12);
            CHECK_REL(sum.energy_kwh * 3.6e6, sum.energy.total, 1e-12);
            /* The bed heats first, then the hot end (the order PrusaSlicer and
               CuraEngine write): the heat-up takes the two heat-up times. */
            t_bed = heat_time(&pr.bed, ps.bed_temp_k, ps.ambient_k);
            t_hot = heat_time(&pr.hot_end, ps.nozzle_temp_k, ps.ambient_k);
            CHECK_REL(sum.heat_up_s, t_bed + t_hot, 1e-9);
            CHECK_REL(sum.time_s, sum.heat_up_s + sum.print_time_s, 1e-12);
            for (i = 0; i < sum.layers; ++i) {
                if (!EXPECT_OK(mw_energy_layer(e, i, &layer)))
                    break;
                lines += layer.energy.total;
            }
            CHECK(lines > 0 && lines < sum.energy.total);
            EXPECT_ERR(mw_energy_layer(e, sum.layers, &layer), MW_ERR_INVALID_ARGUMENT, "layer 50");
            /* A 20 x 20 x 10 mm box is a plausible part: no size warning. */
            CHECK_NEAR(sum.size_mm[0], 20.0, 1e-12);
            CHECK_NEAR(sum.size_mm[2], 10.0, 1e-12);
            CHECK(sum.warnings == 0);
            if (EXPECT_OK(mw_energy_warnings(e, &text)))
                CHECK(text != NULL && text[0] == '\0');
        }
        mw_energy_free(e);
        e = NULL;
    }
    mw_mesh_free(m);
    /* The same box in metres (0.02 x 0.02 x 0.01), read as mm: estimated, and
       flagged with the factor that fixes it. */
    for (i = 0; i < 24; ++i)
        xyz[i] = CUBE_XYZ[i] * (i % 3 == 2 ? 0.01 : 0.02);
    m = MAKE_MESH(xyz, 24, CUBE_TRI, 36, 0);
    if (m == NULL)
        return;
    ps.layer_height_mm = 0.005;
    ps.infill.line_width = 0.004;
    if (EXPECT_OK(mw_energy_estimate(m, "pla", "mk3s", &ps, &e))) {
        if (EXPECT_OK(mw_energy_summary(e, &sum)))
            CHECK(sum.warnings == MW_WARNING_TOO_SMALL);
        if (EXPECT_OK(mw_energy_warnings(e, &text)))
            CHECK(text != NULL && strstr(text, "if it is in metres, scale it by 1000") != NULL);
        EXPECT_ERR(mw_energy_warnings(e, NULL), MW_ERR_NULL_POINTER, "out");
        mw_energy_free(e);
        e = NULL;
    }
    EXPECT_ERR(mw_energy_warnings(NULL, &text), MW_ERR_NULL_POINTER, "estimate");
    mw_mesh_free(m);
    ps.layer_height_mm = 0.2;
    ps.infill.line_width = 0.4;
    for (i = 0; i < 24; ++i)
        xyz[i] = CUBE_XYZ[i] * (i % 3 == 2 ? 10.0 : 20.0);
    m = MAKE_MESH(xyz, 24, CUBE_TRI, 36, 0);
    if (m == NULL)
        return;
    /* Defaults through NULLs: TPU on mk3s. */
    if (EXPECT_OK(mw_energy_estimate(m, NULL, NULL, NULL, &e)))
        mw_energy_free(e);
    e = untouched;
    ps.speeds.infill_mm_s = 0;
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &ps, &e), MW_ERR_INVALID_ARGUMENT, "infill speed");
    ps.speeds.infill_mm_s = 80;
    ps.shells.solid_below_area_mm2 = -1;
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &ps, &e), MW_ERR_INVALID_ARGUMENT,
               "solid infill below area");
    ps.shells.solid_below_area_mm2 = 70;
    ps.nozzle_temp_k = 215; /* kelvin: below room temperature */
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &ps, &e), MW_ERR_INVALID_ARGUMENT, "kelvin");
    ps.nozzle_temp_k = 488.15;
    ps.supports = 2;
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &ps, &e), MW_ERR_INVALID_ARGUMENT, "supports");
    ps.supports = 0;
    EXPECT_ERR(mw_energy_estimate(NULL, "pla", "mk3s", &ps, &e), MW_ERR_NULL_POINTER, "mesh");
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &ps, NULL), MW_ERR_NULL_POINTER, "out");
    CHECK(e == untouched);
    EXPECT_ERR(mw_energy_summary(NULL, &sum), MW_ERR_NULL_POINTER, "estimate");
    mw_energy_free(NULL);
    mw_mesh_free(m);
}

/* Power-log integral (Eq 29): a linear ramp P = 100 + 20 t W, sampled
 * unevenly on [0, 10] s, is integrated exactly by the trapezoid rule:
 * E = 100 (b - a) + 10 (b^2 - a^2) J on [a, b]. */

/* Material and printer files that are no regular file or no UTF-8; an
   energy that overflows. */
static void test_energy_bad_input(const char *tmp_dir)
{
    MwMaterial mat, mat0;
    MwPrinter prn, prn0;
    double j = SENTINEL_DOUBLE;
    char path[4096];

    memset(&mat, 0xA5, sizeof mat);
    memset(&prn, 0xA5, sizeof prn);
    mat0 = mat;
    prn0 = prn;
    join(path, sizeof path, tmp_dir, "zero.json");
    if (CHECK(symlink("/dev/zero", path) == 0)) {
        EXPECT_ERR(mw_material_lookup(path, &mat), MW_ERR_IO, "not a regular file");
        EXPECT_ERR(mw_printer_lookup(path, &prn), MW_ERR_IO, "not a regular file");
    }
    join(path, sizeof path, tmp_dir, "latin1.json");
    if (CHECK(write_file(path, "{\"name\": \"p\xe9t\"}", 15))) {
        EXPECT_ERR(mw_material_lookup(path, &mat), MW_ERR_PARSE, "invalid UTF-8 at byte 11");
        EXPECT_ERR(mw_printer_lookup(path, &prn), MW_ERR_PARSE, "line 1");
    }
    CHECK(memcmp(&mat, &mat0, sizeof mat) == 0);
    CHECK(memcmp(&prn, &prn0, sizeof prn) == 0);
    /* rho V [c (T_m - T_a) + X] for V = 1e308 mm^3 is past f64. */
    EXPECT_ERR(mw_melting_energy("pla", 1e308, 483.15, 295.15, &j), MW_ERR_INVALID_ARGUMENT, "overflows");
    CHECK(j == SENTINEL_DOUBLE);
    EXPECT_OK(mw_melting_energy("pla", 1e3, 483.15, 295.15, &j));
    CHECK(j > 0 && j < 1e6);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)data_dir;
    test_energy();
    test_energy_bad_input(tmp_dir);
}
