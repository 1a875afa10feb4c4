/*
 * bad_input.c: bad input at the C boundary returns a status code and never crashes (run by
 * crates/nmp-cli/tests/export_c.rs, which builds it against libnmp_c.a). Prints "ok" and exits
 * 0 when every call returned the expected code.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "nmp.h"

static int failures = 0;

#define EXPECT(call, want)                                                                     \
    do {                                                                                       \
        NmpStatus got_ = (call);                                                               \
        if (got_ != (want)) {                                                                  \
            fprintf(stderr, "%s:%d: %s returned %d, expected %d\n", __FILE__, __LINE__, #call,  \
                    (int)got_, (int)(want));                                                   \
            failures++;                                                                        \
        }                                                                                      \
    } while (0)

static NmpController ctrl;          /* zeroed: uninitialized */
static NmpStateSpace plant;
static NmpFramePlayback frames;
static NmpSmithPredictor smith;
static NmpWaveFilter wcf;
static NmpWaveChamber wave;

int main(void) {
    const double table[4] = {1.0, 2.0, 3.0, 4.0};
    const double nominal[4] = {0.0, 0.5, 1.0, 1.5};
    double bad_table[4] = {1.0, 2.0, 0.0, 4.0};
    NmpSection sections[NMP_MAX_SECTIONS + 1];
    NmpStepParts parts;
    double y = 0.0;
    memset(&parts, 0, sizeof parts);
    for (int i = 0; i <= NMP_MAX_SECTIONS; i++) {
        EXPECT(nmp_section_pid(1.0, 2.0, 0.01, 1e-3, 1e-3, &sections[i]), NMP_OK);
    }
    NmpControllerConfig c = {table, 4, 4.0, nominal, 4, 1.5, 0, 0, sections, 2};

    /* uninitialized (zeroed) structs */
    EXPECT(nmp_controller_step(&ctrl, 0.0, &parts), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_controller_step(&ctrl, NAN, &parts), NMP_ERROR_UNINITIALIZED); /* checked first */
    EXPECT(nmp_controller_flush_tiny(&ctrl), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_state_space_output(&plant, &y), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_state_space_advance(&plant, 1.0), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_frame_playback_step(&frames, &y), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_smith_step(&smith, 1.0, &y), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_wave_filter_step(&wcf, 1.0, &y), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_wave_chamber_step(&wave, 1.0, &y), NMP_ERROR_UNINITIALIZED);

    /* null pointers */
    EXPECT(nmp_controller_init(NULL, &c), NMP_ERROR_NULL);
    EXPECT(nmp_controller_init(&ctrl, NULL), NMP_ERROR_NULL);
    EXPECT(nmp_controller_step(NULL, 0.0, &parts), NMP_ERROR_NULL);
    EXPECT(nmp_controller_flush_tiny(NULL), NMP_ERROR_NULL);
    NmpControllerConfig null_table = c;
    null_table.u_ff = NULL;
    EXPECT(nmp_controller_init(&ctrl, &null_table), NMP_ERROR_NULL);
    NmpControllerConfig null_sections = c;
    null_sections.sections = NULL;
    EXPECT(nmp_controller_init(&ctrl, &null_sections), NMP_ERROR_NULL);
    EXPECT(nmp_state_space_init(&plant, 1, NULL, table, table, 0.0), NMP_ERROR_NULL);
    EXPECT(nmp_state_space_output(NULL, &y), NMP_ERROR_NULL);
    EXPECT(nmp_section_pid(1.0, 1.0, 0.0, 1e-3, 1e-3, NULL), NMP_ERROR_NULL);
    EXPECT(nmp_smith_init(&smith, NULL, 1, 3.5, 1.0, NULL), NMP_ERROR_NULL);
    EXPECT(nmp_wave_filter_init(&wcf, NULL, 1e-4, 3), NMP_ERROR_NULL);

    /* a table length of zero */
    NmpControllerConfig empty = c;
    empty.u_ff_len = 0;
    EXPECT(nmp_controller_init(&ctrl, &empty), NMP_ERROR_LENGTH);
    EXPECT(nmp_state_space_init(&plant, 0, table, table, table, 0.0), NMP_ERROR_LENGTH);
    EXPECT(nmp_frame_playback_init(&frames, table, 0, 2, 2, table, table, 0.0), NMP_ERROR_LENGTH);

    /* above the capacities */
    NmpControllerConfig many = c;
    many.n_sections = NMP_MAX_SECTIONS + 1;
    EXPECT(nmp_controller_init(&ctrl, &many), NMP_ERROR_CAPACITY);
    EXPECT(nmp_state_space_init(&plant, NMP_MAX_ORDER + 1, table, table, table, 0.0),
           NMP_ERROR_CAPACITY);
    EXPECT(nmp_frame_playback_init(&frames, table, 4, 2, NMP_MAX_FRAME + 1, table, table, 0.0),
           NMP_ERROR_CAPACITY);
    EXPECT(nmp_smith_init(&smith, sections, NMP_MAX_SECTIONS + 1, 3.5, 1.0, NULL),
           NMP_ERROR_CAPACITY);
    EXPECT(nmp_smith_init(&smith, sections, 1, (double)NMP_MAX_DELAY, 1.0, NULL),
           NMP_ERROR_CAPACITY);
    NmpChamber long_chamber = {343.4, 100.0, 0.5, 0.92, 0.92};
    EXPECT(nmp_wave_filter_init(&wcf, &long_chamber, 1e-4, 3), NMP_ERROR_CAPACITY);

    /* NaN and infinite values */
    bad_table[2] = NAN;
    NmpControllerConfig nan_table = c;
    nan_table.u_ff = bad_table;
    EXPECT(nmp_controller_init(&ctrl, &nan_table), NMP_ERROR_NOT_FINITE);
    NmpSection nan_sections[2] = {sections[0], sections[1]};
    nan_sections[1].a1 = NAN;
    NmpControllerConfig nan_coefficients = c;
    nan_coefficients.sections = nan_sections;
    EXPECT(nmp_controller_init(&ctrl, &nan_coefficients), NMP_ERROR_NOT_FINITE);
    NmpControllerConfig inf_final = c;
    inf_final.y_nominal_final = INFINITY;
    EXPECT(nmp_controller_init(&ctrl, &inf_final), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_state_space_init(&plant, 2, bad_table, table, table, 0.0), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_smith_init(&smith, nan_sections, 2, 3.5, 1.0, NULL), NMP_ERROR_NOT_FINITE);

    /* out of range */
    NmpControllerConfig far = c;
    far.k0 = NMP_MAX_SAMPLE_INDEX + 1;
    EXPECT(nmp_controller_init(&ctrl, &far), NMP_ERROR_PARAMETER);
    EXPECT(nmp_section_pid(1.0, 1.0, 0.0, 0.0, 1e-3, &sections[0]), NMP_ERROR_PARAMETER);
    EXPECT(nmp_section_notch(1e4, 0.01, 0.5, 1e-3, &sections[0]), NMP_ERROR_PARAMETER);
    EXPECT(nmp_smith_init(&smith, sections, 1, -1.0, 1.0, NULL), NMP_ERROR_PARAMETER);
    NmpChamber bad_chamber = {343.4, 2.2, 3.0, 0.92, 0.92};
    EXPECT(nmp_wave_filter_init(&wcf, &bad_chamber, 1e-4, 3), NMP_ERROR_PARAMETER);
    NmpChamber chamber = {343.4, 2.2, 0.5, 0.92, 0.92};
    EXPECT(nmp_wave_filter_init(&wcf, &chamber, 1e-4, 4), NMP_ERROR_PARAMETER);

    /* a failed init leaves the struct uninitialized */
    EXPECT(nmp_controller_step(&ctrl, 0.0, &parts), NMP_ERROR_UNINITIALIZED);

    /* good input works, and bad steps change nothing */
    EXPECT(nmp_controller_init(&ctrl, &c), NMP_OK);
    EXPECT(nmp_controller_step(&ctrl, NAN, &parts), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_controller_step(&ctrl, 0.0, NULL), NMP_ERROR_NULL);
    EXPECT(nmp_controller_step(&ctrl, 0.0, &parts), NMP_OK);
    if (parts.u_ff != 1.0 || parts.y_nominal != 0.0) {
        fprintf(stderr, "the first step played u_ff %g, y_nominal %g (want 1, 0)\n", parts.u_ff,
                parts.y_nominal);
        failures++;
    }
    EXPECT(nmp_state_space_init(&plant, 1, table, table, table, 0.0), NMP_OK);
    EXPECT(nmp_state_space_advance(&plant, INFINITY), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_state_space_output(&plant, NULL), NMP_ERROR_NULL);
    EXPECT(nmp_smith_init(&smith, sections, 1, 3.5, 0.5, &sections[1]), NMP_OK);
    EXPECT(nmp_smith_step(&smith, 1.0, &y), NMP_OK);
    EXPECT(nmp_wave_filter_init(&wcf, &chamber, 1e-4, 3), NMP_OK);
    EXPECT(nmp_wave_chamber_init(&wave, &chamber, 1e-4, 5), NMP_OK);
    EXPECT(nmp_wave_filter_step(&wcf, NAN, &y), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_wave_chamber_step(&wave, 1.0, &y), NMP_OK);
    const double states[4] = {0.0, 0.0, 1.0, 1.0};
    const double g[2] = {0.5, 0.25};
    EXPECT(nmp_frame_playback_init(&frames, states, 4, 2, 1, g, g, 7.0), NMP_OK);
    EXPECT(nmp_frame_playback_step(&frames, &y), NMP_OK);
    EXPECT(nmp_frame_playback_step(&frames, NULL), NMP_ERROR_NULL);
    /* a failed re-init leaves a good struct uninitialized, whatever the reason */
    EXPECT(nmp_state_space_init(&plant, NMP_MAX_ORDER + 1, table, table, table, 0.0),
           NMP_ERROR_CAPACITY);
    EXPECT(nmp_state_space_output(&plant, &y), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_controller_init(&ctrl, NULL), NMP_ERROR_NULL);
    EXPECT(nmp_controller_step(&ctrl, 0.0, &parts), NMP_ERROR_UNINITIALIZED);
    EXPECT(nmp_frame_playback_init(&frames, states, 3, 2, 1, g, g, 7.0), NMP_ERROR_LENGTH);
    EXPECT(nmp_frame_playback_step(&frames, &y), NMP_ERROR_UNINITIALIZED);

    /* issue 36 item 11: a NaN input to every entry point that takes a value */
    EXPECT(nmp_state_space_init(&plant, 1, table, table, table, 2.0), NMP_OK);
    y = -12345.0;
    EXPECT(nmp_state_space_output_with_input(&plant, NAN, &y), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_state_space_output_with_input(&plant, -INFINITY, &y), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_state_space_advance(&plant, NAN), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_smith_step(&smith, NAN, &y), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_wave_chamber_step(&wave, INFINITY, &y), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_controller_init(&ctrl, &c), NMP_OK);
    EXPECT(nmp_controller_step(&ctrl, INFINITY, &parts), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_section_pid(NAN, 1.0, 0.0, 1e-3, 1e-3, &sections[0]), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_section_notch(100.0, 0.01, 0.5, INFINITY, &sections[0]), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_section_lead(NAN, 9.0, 1e-3, &sections[0]), NMP_ERROR_NOT_FINITE);
    if (y != -12345.0) {
        fprintf(stderr, "a refused call wrote its output (%g)\n", y);
        failures++;
    }

    /* the state overflows: the advance is refused, the state and the output stay finite */
    {
        const double two = 2.0, one = 1.0;
        double last = 0.0;
        NmpStatus st = NMP_OK;
        int k;
        EXPECT(nmp_state_space_init(&plant, 1, &two, &one, &one, 0.0), NMP_OK);
        for (k = 0; k < 2000 && st == NMP_OK; k++) {
            st = nmp_state_space_advance(&plant, 1e300);
            if (st == NMP_OK) {
                EXPECT(nmp_state_space_output(&plant, &last), NMP_OK);
            }
        }
        EXPECT(st, NMP_ERROR_NOT_FINITE);
        EXPECT(nmp_state_space_output(&plant, &y), NMP_OK);
        if (!(y == last && isfinite(y) && y > 1e307)) {
            fprintf(stderr, "after a refused advance the output is %g (want %g)\n", y, last);
            failures++;
        }
        /* a finite state whose output C x overflows */
        const double zero = 0.0, huge = 1e300;
        EXPECT(nmp_state_space_init(&plant, 1, &zero, &one, &huge, huge), NMP_OK);
        EXPECT(nmp_state_space_advance(&plant, 1e300), NMP_OK);
        EXPECT(nmp_state_space_output(&plant, &y), NMP_ERROR_NOT_FINITE);
        EXPECT(nmp_state_space_output_with_input(&plant, 0.0, &y), NMP_ERROR_NOT_FINITE);
        EXPECT(nmp_state_space_advance(&plant, 0.0), NMP_OK);
        EXPECT(nmp_state_space_output_with_input(&plant, 1e300, &y), NMP_ERROR_NOT_FINITE);
        EXPECT(nmp_state_space_output(&plant, &y), NMP_OK);
    }

    /* tables that disagree: u_ff_len != y_nominal_len, either way */
    NmpControllerConfig shorter = c;
    shorter.y_nominal_len = 3;
    EXPECT(nmp_controller_init(&ctrl, &shorter), NMP_ERROR_LENGTH);
    EXPECT(nmp_controller_step(&ctrl, 0.0, &parts), NMP_ERROR_UNINITIALIZED);
    shorter = c;
    shorter.u_ff_len = 3;
    EXPECT(nmp_controller_init(&ctrl, &shorter), NMP_ERROR_LENGTH);

    /* the rule: a refused step leaves the controller's bytes as they were */
    {
        static NmpController copy;
        NmpSection unstable[2] = {sections[0], {1.0, 0.0, 0.0, -2.0, 0.0}};
        NmpControllerConfig growing = c;
        NmpStatus st = NMP_OK;
        int k;
        growing.sections = unstable;
        EXPECT(nmp_controller_init(&ctrl, &c), NMP_OK);
        EXPECT(nmp_controller_step(&ctrl, 0.0, &parts), NMP_OK);
        memcpy(&copy, &ctrl, sizeof ctrl);
        EXPECT(nmp_controller_step(&ctrl, NAN, &parts), NMP_ERROR_NOT_FINITE);
        EXPECT(nmp_controller_step(&ctrl, 1e308, &parts), NMP_ERROR_NOT_FINITE);
        if (memcmp(&copy, &ctrl, sizeof ctrl) != 0) {
            fprintf(stderr, "a refused controller step changed the controller\n");
            failures++;
        }
        /* the feedback doubles every sample until it would overflow */
        EXPECT(nmp_controller_init(&ctrl, &growing), NMP_OK);
        for (k = 0; k < 5000 && st == NMP_OK; k++) {
            memcpy(&copy, &ctrl, sizeof ctrl);
            st = nmp_controller_step(&ctrl, 1e-3, &parts);
            if (st == NMP_OK && !isfinite(parts.u)) {
                fprintf(stderr, "NMP_OK with u = %g\n", parts.u);
                failures++;
            }
        }
        EXPECT(st, NMP_ERROR_NOT_FINITE);
        if (memcmp(&copy, &ctrl, sizeof ctrl) != 0) {
            fprintf(stderr, "a refused (overflowing) controller step changed the controller\n");
            failures++;
        }
    }

    /* a frame whose input overflows: refused, and the playback does not move on */
    {
        const double big_states[4] = {1.0, 2.0, 1.5e308, 0.0};
        const double g_next[2] = {1.0, 2.0}, g_prev[2] = {1.0, 1.0};
        EXPECT(nmp_frame_playback_init(&frames, big_states, 4, 1, 2, g_next, g_prev, 0.0),
               NMP_OK);
        EXPECT(nmp_frame_playback_step(&frames, &y), NMP_OK);
        EXPECT(nmp_frame_playback_step(&frames, &y), NMP_OK);
        EXPECT(nmp_frame_playback_step(&frames, &y), NMP_ERROR_NOT_FINITE);
        EXPECT(nmp_frame_playback_step(&frames, &y), NMP_ERROR_NOT_FINITE);
        if (y != 5.0) {
            fprintf(stderr, "the frame playback wrote %g on a refusal (want 5)\n", y);
            failures++;
        }
    }

    /* in-range chamber parameters whose coefficients overflow */
    NmpChamber tiny = {1.0, 1e-300, 0.0, 1e-10, 0.5};
    EXPECT(nmp_wave_filter_init(&wcf, &tiny, 1e-300, 3), NMP_ERROR_NOT_FINITE);
    EXPECT(nmp_wave_filter_step(&wcf, 1.0, &y), NMP_ERROR_UNINITIALIZED);

    if (nmp_controller_size() != sizeof(NmpController) ||
        nmp_state_space_size() != sizeof(NmpStateSpace) ||
        nmp_frame_playback_size() != sizeof(NmpFramePlayback) ||
        nmp_smith_size() != sizeof(NmpSmithPredictor) || nmp_wave_size() != sizeof(NmpWaveFilter)) {
        fprintf(stderr, "the struct sizes of nmp.h and the library disagree\n");
        failures++;
    }
    if (failures) {
        fprintf(stderr, "%d failures\n", failures);
        return 1;
    }
    printf("ok\n");
    return 0;
}
