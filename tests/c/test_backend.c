/*
 * test_backend.c: MwPrintSettings.backend (ABI 5). The defaults are the mesh
 * model with no slicer strings; an unknown backend and slicer strings with
 * the model are refused naming the field, nothing written; a missing
 * PrusaSlicer or CuraEngine is MW_ERR_IO naming the executable and `apt-get
 * install prusa-slicer` / `cura-engine`; and the real prusa-slicer and
 * CuraEngine through mw_energy_estimate give the figures of `morphwatt
 * energy --slicer prusa|cura --json` (MW_CLI, the CLI of the same build, run
 * here on the same box), whose kept G-code read by mw_gcode_estimate has the
 * same layers. CuraEngine's definition is fdmprinter.def.json of
 * $MORPHWATT_CURA_DEFS (tests/run sets it), else of
 * /usr/share/cura/resources/definitions.
 */
#include "common.h"

#ifndef MW_CLI
#error "MW_CLI: the path of the morphwatt CLI (tests/c/CMakeLists.txt defines it)"
#endif

/* The number after the first "key": in `json` (a top-level key of the CLI's
   report precedes its "layers"), NaN when absent. */
static double json_number(const char *json, const char *key)
{
    char pat[128];
    const char *p;
    snprintf(pat, sizeof pat, "\"%s\":", key);
    p = strstr(json, pat);
    return p == NULL ? NAN : strtod(p + strlen(pat), NULL);
}

/* How many times `needle` occurs in `text`. */
static size_t count(const char *text, const char *needle)
{
    size_t n = 0;
    for (text = strstr(text, needle); text != NULL; text = strstr(text + 1, needle))
        ++n;
    return n;
}

/* The stdout of `cmd` (malloc'd, NUL-terminated; NULL when it failed). */
static char *run_capture(const char *cmd)
{
    FILE *f = popen(cmd, "r");
    size_t len = 0, cap = 1 << 16;
    char *buf = malloc(cap), *grown;
    int status;
    if (f == NULL || buf == NULL) {
        if (f != NULL)
            pclose(f);
        free(buf);
        return NULL;
    }
    for (;;) {
        size_t n = fread(buf + len, 1, cap - len - 1, f);
        len += n;
        if (n == 0)
            break;
        if (cap - len - 1 == 0) {
            grown = realloc(buf, cap * 2);
            if (grown == NULL)
                break;
            buf = grown;
            cap *= 2;
        }
    }
    buf[len] = '\0';
    status = pclose(f);
    if (status != 0) {
        fprintf(stderr, "`%s` exited with %d:\n%s\n", cmd, status, buf);
        free(buf);
        return NULL;
    }
    return buf;
}

/* `ps` (a slicer backend) through mw_energy_estimate on `m` against the
   CLI's `json` for the same box, whose G-code the CLI kept in `gcode`: the
   same figures, `layers` layers, and the layers of mw_gcode_estimate of
   `gcode`. */
static void check_real_slice(const char *name, const MwMesh *m, const MwPrintSettings *ps, const char *json,
                             const char *gcode, size_t layers)
{
    MwEnergyEstimate *e = NULL;
    MwGcodeEstimate *g = NULL;
    MwEnergySummary sum;
    MwGcodeSummary gs;
    MwEnergyLayer layer;
    MwGcodeLayer gl;
    double t_cli, layer_time = 0.0;
    size_t i;

    if (EXPECT_OK(mw_energy_estimate(m, "pla", "mk3s", ps, &e)) && EXPECT_OK(mw_energy_summary(e, &sum))) {
        t_cli = json_number(json, "time_s");
        printf("real slice (%s): %.3f s printing + %.3f s heat-up (CLI time_s %.3f s), %.2f mm filament, "
               "%.5f kWh, %zu layers\n",
               name, sum.print_time_s, sum.heat_up_s, t_cli, sum.filament_mm, sum.energy_kwh, sum.layers);
        CHECK_REL(sum.print_time_s, t_cli, 1e-9);
        CHECK_REL(sum.heat_up_s, json_number(json, "heat_wait_s"), 1e-9);
        CHECK_REL(sum.time_s, sum.print_time_s + sum.heat_up_s, 1e-12);
        CHECK_REL(sum.filament_mm, json_number(json, "filament_mm"), 1e-9);
        CHECK_REL(sum.mass_g, json_number(json, "mass_g"), 1e-9);
        CHECK_REL(sum.energy_kwh, json_number(json, "energy_kwh"), 1e-9);
        CHECK_REL(sum.cost, json_number(json, "cost"), 1e-9);
        CHECK_REL(sum.energy.total, sum.energy_kwh * 3.6e6, 1e-12);
        CHECK(isnan(sum.eq28_time_s) && isnan(sum.extrusion_mm) && sum.support_columns == 0);
        CHECK_NEAR(sum.size_mm[0], 20.0, 1e-12);
        CHECK(sum.warnings == 0);
        CHECK_SIZE(sum.layers, count(json, "\"index\":"));
        CHECK_SIZE(sum.layers, layers);
        if (EXPECT_OK(mw_gcode_estimate(gcode, "mk3s", "pla", &g)) && EXPECT_OK(mw_gcode_summary(g, &gs))) {
            CHECK_SIZE(gs.layers, sum.layers);
            CHECK_REL(gs.time_s, sum.print_time_s, 1e-12);
            for (i = 0; i < sum.layers && i < gs.layers; ++i) {
                if (!EXPECT_OK(mw_energy_layer(e, i, &layer)) || !EXPECT_OK(mw_gcode_layer(g, i, &gl)))
                    break;
                CHECK(layer.z == gl.z && layer.filament_mm == gl.filament_mm);
                CHECK_REL(layer.time_s, gl.time_s, 1e-12);
                CHECK_REL(layer.energy.total, gl.energy.total, 1e-12);
                /* the hot end's set-point in the G-code: PLA's, 400-600 K */
                CHECK(layer.nozzle_temp_k > 400.0 && layer.nozzle_temp_k < 600.0);
                layer_time += layer.time_s;
            }
            CHECK(layer_time > 0.0 && layer_time <= sum.time_s);
        }
        mw_gcode_free(g);
    }
    mw_energy_free(e);
}

/* The Cura definition the test gives CuraEngine, in `out`; 0 when none is
   found. */
static int cura_definition(char *out, size_t cap)
{
    const char *defs = getenv("MORPHWATT_CURA_DEFS");
    join(out, cap, defs != NULL && *defs != '\0' ? defs : "/usr/share/cura/resources/definitions",
         "fdmprinter.def.json");
    return file_exists(out);
}

static void test_backend(const char *dir)
{
    MwPrintSettings ps, bad;
    MwEnergyEstimate *e = NULL, *untouched = (MwEnergyEstimate *)(void *)&g_sentinel_storage;
    MwEnergySummary sum;
    double xyz[24];
    char stl[4200], gcode[4200], missing[4200], cura_gcode[4200], cura_missing[4200], def[4200], cmd[13000];
    char *json;
    size_t i;
    MwMesh *m;

    /* A 20 x 20 x 10 mm box, saved for the CLI (binary STL holds it exactly). */
    for (i = 0; i < 24; ++i)
        xyz[i] = CUBE_XYZ[i] * (i % 3 == 2 ? 10.0 : 20.0);
    m = MAKE_MESH(xyz, 24, CUBE_TRI, 36, 0);
    if (m == NULL)
        return;
    join(stl, sizeof stl, dir, "box.stl");
    join(gcode, sizeof gcode, dir, "box.gcode");
    join(cura_gcode, sizeof cura_gcode, dir, "box_cura.gcode");
    join(missing, sizeof missing, dir, "no-such-prusa-slicer");
    join(cura_missing, sizeof cura_missing, dir, "no-such-CuraEngine");
    if (!EXPECT_OK(mw_mesh_save(m, stl, MW_FORMAT_STL)) || !EXPECT_OK(mw_print_settings_default("pla", &ps))) {
        mw_mesh_free(m);
        return;
    }

    /* The defaults: the model, no slicer strings; it estimates in-process. */
    CHECK(ps.backend == MW_BACKEND_MODEL);
    CHECK(ps.slicer_executable == NULL && ps.slicer_config == NULL);
    if (EXPECT_OK(mw_energy_estimate(m, "pla", "mk3s", &ps, &e))) {
        if (EXPECT_OK(mw_energy_summary(e, &sum)))
            CHECK(sum.extrusion_mm > 0.0 && !isnan(sum.eq28_time_s));
        mw_energy_free(e);
    }

    /* Refused, naming the field; the output untouched. */
    e = untouched;
    bad = ps;
    bad.backend = 9;
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &bad, &e), MW_ERR_INVALID_ARGUMENT,
               "settings.backend = 9 is not an MwBackend: MW_BACKEND_MODEL (0), MW_BACKEND_PRUSASLICER (1), "
               "MW_BACKEND_CURAENGINE (2)");
    bad = ps;
    bad.slicer_executable = "prusa-slicer";
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &bad, &e), MW_ERR_INVALID_ARGUMENT,
               "settings.slicer_executable is set but settings.backend is MW_BACKEND_MODEL");
    bad.backend = MW_BACKEND_PRUSASLICER;
    bad.slicer_executable = "prusa-\xff";
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &bad, &e), MW_ERR_INVALID_ARGUMENT,
               "settings.slicer_executable is not valid UTF-8");
    bad.slicer_executable = NULL;
    bad.slicer_config = "";
    EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &bad, &e), MW_ERR_INVALID_ARGUMENT,
               "settings.slicer_config is an empty string");

    /* A missing executable: MW_ERR_IO naming it and how to install it. */
    bad = ps;
    bad.backend = MW_BACKEND_PRUSASLICER;
    bad.slicer_executable = missing;
    if (EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &bad, &e), MW_ERR_IO, "apt-get install prusa-slicer"))
        CHECK(strstr(mw_last_error(), missing) != NULL && strstr(mw_last_error(), "not found") != NULL);
    bad.backend = MW_BACKEND_CURAENGINE;
    bad.slicer_executable = cura_missing;
    if (EXPECT_ERR(mw_energy_estimate(m, "pla", "mk3s", &bad, &e), MW_ERR_IO, "apt-get install cura-engine"))
        CHECK(strstr(mw_last_error(), cura_missing) != NULL && strstr(mw_last_error(), "not found") != NULL);
    CHECK(e == untouched);

    /* The real PrusaSlicer: the CLI's figures for the same box; the G-code's
       layers: PrusaSlicer's 0.35 mm first layer, then 0.2 mm to 10 mm. */
    snprintf(cmd, sizeof cmd, "'%s' energy '%s' --material pla --slicer prusa --json --keep-gcode '%s'", MW_CLI,
             stl, gcode);
    json = run_capture(cmd);
    if (CHECK(json != NULL)) {
        bad = ps;
        bad.backend = MW_BACKEND_PRUSASLICER; /* the one field changed; prusa-slicer on the PATH */
        check_real_slice("prusa", m, &bad, json, gcode, 49);
    }
    free(json);

    /* The real CuraEngine over fdmprinter: Cura's 0.3 mm first layer, then
       0.2 mm to 10 mm. */
    if (!CHECK(cura_definition(def, sizeof def))) {
        fprintf(stderr, "Cura's fdmprinter.def.json not found (%s): set MORPHWATT_CURA_DEFS\n", def);
    } else {
        snprintf(cmd, sizeof cmd,
                 "'%s' energy '%s' --material pla --slicer cura --definition '%s' --json --keep-gcode '%s'",
                 MW_CLI, stl, def, cura_gcode);
        json = run_capture(cmd);
        if (CHECK(json != NULL)) {
            bad = ps;
            bad.backend = MW_BACKEND_CURAENGINE; /* CuraEngine on the PATH */
            bad.slicer_config = def;
            check_real_slice("cura", m, &bad, json, cura_gcode, 50);
        }
        free(json);
    }
    mw_mesh_free(m);
}

void mw_test_run(const char *data_dir, const char *tmp_dir)
{
    (void)data_dir;
    test_backend(tmp_dir);
}
