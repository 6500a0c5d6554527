/* Installed-package check: build a tetrahedron from buffers, measure it. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "morphwatt.h"

int main(void) {
    const double xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const uint32_t tri[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    MwMesh *mesh = NULL;
    MwMeasures m;
    if (mw_abi_version() != MW_ABI_VERSION) {
        fprintf(stderr, "ABI mismatch: library %u, header %u\n", mw_abi_version(), MW_ABI_VERSION);
        return 1;
    }
    if (mw_mesh_from_buffers(xyz, 12, tri, 12, 0, &mesh) != MW_OK) {
        fprintf(stderr, "from_buffers: %s\n", mw_last_error());
        return 1;
    }
    if (mw_mesh_measure(mesh, &m) != MW_OK) {
        fprintf(stderr, "measure: %s\n", mw_last_error());
        mw_mesh_free(mesh);
        return 1;
    }
    mw_mesh_free(mesh);
    /* A unit right tetrahedron has volume 1/6. */
    if (fabs(m.volume - 1.0 / 6.0) > 1e-15) {
        fprintf(stderr, "volume %.17g, expected 1/6\n", m.volume);
        return 1;
    }
    printf("consumer ok: morphwatt %s, volume %.6f\n", mw_version(), m.volume);
    return 0;
}
