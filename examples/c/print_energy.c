/*
 * print_energy: what a slicer integrator needs from morphwatt, in one file.
 *
 * Loads a closed mesh in mm (STL, OBJ or OFF), checks it, estimates printing
 * it (time, filament, energy per layer and in total), and prints the
 * estimate's breakdown and its three most expensive layers.
 *
 *   print_energy MESH [MATERIAL [PRINTER [LAYER_HEIGHT_MM]]]
 *   print_energy part.stl pla mk3s 0.2
 *
 * MATERIAL is tpu, pla, petg, abs or a material JSON file; PRINTER is mk3s,
 * cr10, corexy or a printer JSON file. Build it against an installed
 * morphwatt with CMake (examples/c/CMakeLists.txt: find_package(morphwatt))
 * or with pkg-config:
 *
 *   cc print_energy.c $(pkg-config --cflags --libs morphwatt) -o print_energy
 *
 * Every call returns an MwStatus; on failure mw_last_error() says what was
 * wrong (on this thread). Handles are freed with their _free call.
 */
#include <stdio.h>
#include <stdlib.h>
#include "morphwatt.h"

static int fail(const char *what) {
    fprintf(stderr, "print_energy: %s: %s\n", what, mw_last_error());
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 2 || argc > 5) {
        fprintf(stderr, "usage: print_energy MESH [MATERIAL [PRINTER [LAYER_HEIGHT_MM]]]\n");
        return 2;
    }
    const char *material = argc > 2 ? argv[2] : "tpu";
    const char *printer = argc > 3 ? argv[3] : "mk3s";

    /* The header and the library must agree on the ABI. */
    if (mw_abi_version() != MW_ABI_VERSION) {
        fprintf(stderr, "print_energy: library ABI %u, header ABI %u\n", mw_abi_version(),
                MW_ABI_VERSION);
        return 1;
    }

    MwMesh *mesh = NULL;
    if (mw_mesh_load(argv[1], 0, &mesh) != MW_OK)
        return fail(argv[1]);
    MwValidation v;
    if (mw_mesh_validate(mesh, &v) != MW_OK) {
        mw_mesh_free(mesh);
        return fail("validate");
    }
    if (!v.watertight || !v.manifold || !v.consistently_oriented) {
        fprintf(stderr,
                "print_energy: %s is not a closed, consistently oriented manifold (%zu boundary "
                "edges, %zu non-manifold edges, %zu non-manifold vertices, %zu inconsistent edges, "
                "%zu degenerate faces): no inside to print. `morphwatt inspect %s` lists the "
                "defects; weld or repair the mesh.\n",
                argv[1], v.boundary_edges, v.non_manifold_edges, v.non_manifold_vertices,
                v.inconsistent_edges, v.degenerate_faces, argv[1]);
        mw_mesh_free(mesh);
        return 1;
    }

    MwMeasures m;
    if (mw_mesh_measure(mesh, &m) != MW_OK) {
        mw_mesh_free(mesh);
        return fail("measure");
    }
    printf("mesh %zu faces, volume %.6f mm3, area %.6f mm2\n", v.faces, m.volume, m.area);

    /* Start from the material's defaults, then change what the job needs. */
    MwPrintSettings ps;
    if (mw_print_settings_default(material, &ps) != MW_OK) {
        mw_mesh_free(mesh);
        return fail(material);
    }
    if (argc > 4) {
        char *end = NULL;
        ps.layer_height_mm = strtod(argv[4], &end);
        if (end == argv[4] || *end != '\0') {
            fprintf(stderr, "print_energy: layer height %s is not a number\n", argv[4]);
            mw_mesh_free(mesh);
            return 2;
        }
    }
    ps.supports = 1;

    MwEnergyEstimate *est = NULL;
    MwStatus st = mw_energy_estimate(mesh, material, printer, &ps, &est);
    mw_mesh_free(mesh);
    if (st != MW_OK)
        return fail("estimate");

    MwEnergySummary s;
    if (mw_energy_summary(est, &s) != MW_OK) {
        mw_energy_free(est);
        return fail("summary");
    }
    /* A mesh in metres or inches read as mm is a few strands of filament:
       the estimate stands, but say so (scale the mesh, then estimate again). */
    const char *warnings = NULL;
    if (s.warnings != 0 && mw_energy_warnings(est, &warnings) == MW_OK)
        fprintf(stderr, "print_energy: warning: %s: %s\n", argv[1], warnings);
    printf("size %.3f x %.3f x %.3f mm\n", s.size_mm[0], s.size_mm[1], s.size_mm[2]);
    printf("layers %zu, time %.0f s (heat-up %.0f s), filament %.1f mm, %.2f g\n", s.layers,
           s.time_s, s.heat_up_s, s.filament_mm, s.mass_g);
    printf("energy %.6f kWh, mean %.1f W, cost %.4f\n", s.energy_kwh, s.mean_power_w, s.cost);
    printf("total_j %.6f\n", s.energy.total);
    printf("  melting %10.1f J\n  heat-up %10.1f J\n  bed     %10.1f J\n", s.energy.melting,
           s.energy.heat_up, s.energy.bed);
    printf("  hot end %10.1f J\n  motion  %10.1f J\n  idle    %10.1f J\n", s.energy.hot_end,
           s.energy.motion, s.energy.idle);

    /* The three layers that cost the most, and the sum over all layers. */
    size_t top[3] = {0, 0, 0};
    double top_j[3] = {-1, -1, -1};
    double layers_j = 0;
    for (size_t i = 0; i < s.layers; i++) {
        MwEnergyLayer l;
        if (mw_energy_layer(est, i, &l) != MW_OK) {
            mw_energy_free(est);
            return fail("layer");
        }
        layers_j += l.energy.total;
        for (int k = 0; k < 3; k++) {
            if (l.energy.total > top_j[k]) {
                for (int j = 2; j > k; j--) {
                    top_j[j] = top_j[j - 1];
                    top[j] = top[j - 1];
                }
                top_j[k] = l.energy.total;
                top[k] = i;
                break;
            }
        }
    }
    for (int k = 0; k < 3 && k < (int)s.layers; k++)
        printf("layer %zu: %.1f J\n", top[k], top_j[k]);
    printf("before the first layer %.1f J\n", s.energy.total - layers_j);
    mw_energy_free(est);
    return 0;
}
