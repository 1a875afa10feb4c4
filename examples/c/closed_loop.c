/*
 * closed_loop.c: an exported design run on its sampled plant through the nmp-c ABI, printing
 * the trace at the samples as `nmp simulate --out` writes it:
 *   t,r,y,y_nominal,u_ff,u_fb,u,error
 *
 * Build (from the repository root, after `cargo build --release -p nmp-c` and
 * `nmp export --plant SPEC --method M --out DIR`):
 *   cc -O2 -std=c99 -I crates/nmp-c/include -I DIR examples/c/closed_loop.c \
 *      target/release/libnmp_c.a -lpthread -ldl -lm -o loop
 *   ./loop > trace.csv
 *
 * Each sample, as nmp simulate steps it: the plant's output C x is measured, the controller
 * steps on it (u = u_ff + u_fb, the feedback on y_nominal - y), the output with the
 * feedthrough C x + D u is recorded, the plant advances under u, and every NMP_FLUSH_EVERY
 * samples the tiny states are flushed. The columns then agree with nmp simulate's bit for bit.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>

#include "nmp.h"
#include "nmp_design.h"

static void check(NmpStatus s, const char *what) {
    if (s != NMP_OK) {
        fprintf(stderr, "closed_loop: %s failed with status %d\n", what, (int)s);
        exit(1);
    }
}

/* static: no allocation, as on a controller */
static NmpController ctrl;
static NmpStateSpace plant;

int main(void) {
    if (nmp_controller_size() != sizeof(NmpController) ||
        nmp_state_space_size() != sizeof(NmpStateSpace)) {
        fprintf(stderr, "closed_loop: nmp.h and the library disagree on the struct sizes\n");
        return 1;
    }
    check(NMP_DESIGN_INIT(&ctrl), "NMP_DESIGN_INIT");
    check(NMP_DESIGN_PLANT_INIT(&plant), "NMP_DESIGN_PLANT_INIT");
    printf("t,r,y,y_nominal,u_ff,u_fb,u,error\n");
    for (size_t i = 0; i < NMP_DESIGN_RUN_SAMPLES; i++) {
        int64_t k = NMP_DESIGN_RUN_START + (int64_t)i;
        double y_measured, y;
        NmpStepParts p;
        check(nmp_state_space_output(&plant, &y_measured), "nmp_state_space_output");
        check(nmp_controller_step(&ctrl, y_measured, &p), "nmp_controller_step");
        check(nmp_state_space_output_with_input(&plant, p.u, &y), "nmp_state_space_output_with_input");
        double t = (double)k * NMP_DESIGN_TS;
        double r = nmp_design_reference[i];
        printf("%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t, r, y, p.y_nominal,
               p.u_ff, p.u_fb, p.u, r - y);
        check(nmp_state_space_advance(&plant, p.u), "nmp_state_space_advance");
        if (i % NMP_FLUSH_EVERY == 0) {
            check(nmp_state_space_flush_tiny(&plant), "nmp_state_space_flush_tiny");
            check(nmp_controller_flush_tiny(&ctrl), "nmp_controller_flush_tiny");
        }
    }
    return 0;
}
