/*
 * bench_step.c: one control step through the C ABI, timed from C (the counterpart of
 * `cargo run --release -p nmp-c --example bench_step`, which times the same controller in
 * Rust): the stage-case8 controller of nmp export (two sections), a 1160-sample table,
 * median and fastest of 11 runs of 2e6 steps after one untimed.
 *
 *   cargo build --release -p nmp-c
 *   cc -O2 -std=c99 -I crates/nmp-c/include examples/c/bench_step.c \
 *      target/release/libnmp_c.a -lpthread -ldl -lm -o bench_step && ./bench_step
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "nmp.h"

#define LEN 1160
#define STEPS 2000000
#define RUNS 11

static double u_ff[LEN], y_nominal[LEN], measured[1024];
static NmpController ctrl;

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double run(const NmpControllerConfig *config) {
    NmpStepParts p;
    volatile double sink = 0.0;
    double acc = 0.0;
    if (nmp_controller_init(&ctrl, config) != NMP_OK) {
        fprintf(stderr, "init failed\n");
        exit(1);
    }
    double t = now();
    for (long i = 0; i < STEPS; i++) {
        NmpStatus s = nmp_controller_step(&ctrl, measured[i & 1023], &p);
        acc += p.u + p.u_ff + p.u_fb + p.y_nominal + (double)s;
    }
    t = now() - t;
    sink = acc;
    (void)sink;
    return t * 1e9 / STEPS;
}

int main(void) {
    const NmpSection sections[2] = {
        {1.3868173193180387e3, 2.7736346329524886e3, 1.3868173136344496e3, -1.3896147173679598e0,
         5.382388533552993e-1},
        {1e0, -1.970197106548527e0, 9.704054747267008e-1, -1.8441861631574756e0,
         8.441861631574756e-1},
    };
    for (int k = 0; k < LEN; k++) {
        u_ff[k] = sin(k * 0.01) * 90.0;
        y_nominal[k] = 1.6e-3 * ((double)k / LEN);
    }
    for (int k = 0; k < 1024; k++) {
        measured[k] = y_nominal[k] + 1e-9 * (double)(k % 7);
    }
    NmpControllerConfig config = {u_ff, LEN, 22.4, y_nominal, LEN, 1.6e-3, -535, -535, sections, 2};
    double times[RUNS];
    run(&config);
    for (int r = 0; r < RUNS; r++) {
        times[r] = run(&config);
    }
    qsort(times, RUNS, sizeof times[0], cmp);
    printf("C loop, nmp_controller_step: median %.2f ns, fastest %.2f ns a step (%d x %d steps)\n",
           times[RUNS / 2], times[0], RUNS, STEPS);
    return 0;
}
