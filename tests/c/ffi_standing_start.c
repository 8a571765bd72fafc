/* Drives halfcar through its C ABI: the error paths, misuse and bounds
 * first, then the
 * standing start (300 N*m rear, flat road) from the static equilibrium.
 * Prints the final state and outputs as exact bit patterns for
 * tests/ffi_c.rs to compare with the Rust run.
 *
 * usage: ffi_standing_start nonlinear|linear STEPS [NAME VALUE]...
 * (NAME VALUE: parameter overrides) */
#include "halfcar.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

static void expect(HalfcarStatus got, HalfcarStatus want, const char *what) {
    if (got != want) {
        char msg[256] = "";
        halfcar_last_error(msg, sizeof msg);
        fprintf(stderr, "FAIL %s: status %d (%s), expected %d; last error: %s\n", what,
                (int)got, halfcar_status_message(got), (int)want, msg);
        failures++;
    }
}

static uint64_t bits(double v) {
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

static void check(int ok, const char *what) {
    if (!ok) {
        fprintf(stderr, "FAIL %s\n", what);
        failures++;
    }
}

static int same(const char *got, const char *want) {
    return got != NULL && strcmp(got, want) == 0;
}

/* wings other than 0/1, unstable or tiny dt, use after destroy, a reset
 * beyond the bounds, a step out of the bounds, the overturn event. */
static void misuse_and_bounds(void) {
    HalfcarSim *sim = NULL;
    const char *wings[] = {"wings"};
    double half[] = {0.5};
    HalfcarInput none = {{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}};
    HalfcarInput full = {{0.0, 5000.0}, {0.0, 0.0}, {0.0, 0.0}};
    HalfcarState state, before;
    uint32_t events = 99;

    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, wings, half, 1, &sim),
           HALFCAR_INVALID_PARAMETER, "create with wings = 0.5");
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-300, NULL, NULL, 0, &sim),
           HALFCAR_INVALID_ARGUMENT, "create with dt = 1e-300");
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 0.05, NULL, NULL, 0, &sim),
           HALFCAR_INVALID_ARGUMENT, "create with an unstable dt = 0.05");
    {
        char msg[512] = "";
        halfcar_last_error(msg, sizeof msg);
        check(strstr(msg, "substeps") != NULL, "the unstable dt message names a remedy");
    }
    check(sim == NULL, "a refused create left no handle");

    /* Use after destroy, and a double destroy, are detected. */
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, NULL, NULL, 0, &sim), HALFCAR_OK,
           "create");
    expect(halfcar_destroy(sim), HALFCAR_OK, "destroy");
    expect(halfcar_step(sim, &none), HALFCAR_INVALID_HANDLE, "step after destroy");
    expect(halfcar_get_state(sim, &state), HALFCAR_INVALID_HANDLE, "state after destroy");
    expect(halfcar_destroy(sim), HALFCAR_INVALID_HANDLE, "second destroy");

    /* Both plants: a reset to a height of -1e152 m is refused, unchanged. */
    for (int kind = 0; kind < 2; kind++) {
        expect(halfcar_create((HalfcarPlantKind)kind, 1e-3, NULL, NULL, 0, &sim), HALFCAR_OK,
               "create");
        if (sim == NULL) return;
        expect(halfcar_equilibrium(sim), HALFCAR_OK, "equilibrium");
        expect(halfcar_get_state(sim, &before), HALFCAR_OK, "state");
        state = before;
        state.q[2] = -1e152;
        expect(halfcar_reset(sim, &state, 0.0), HALFCAR_OUT_OF_BOUNDS, "reset to y_f = -1e152");
        {
            char msg[256] = "";
            halfcar_last_error(msg, sizeof msg);
            check(strstr(msg, "q.y_f") != NULL, "the reset message names q.y_f");
        }
        expect(halfcar_get_state(sim, &state), HALFCAR_OK, "state");
        check(memcmp(&state, &before, sizeof state) == 0, "a refused reset changed the state");
        state = before;
        state.qd[1] = 150.5;
        expect(halfcar_reset(sim, &state, 0.0), HALFCAR_OUT_OF_BOUNDS, "reset to 150.5 m/s");
        if (kind == HALFCAR_PLANT_NONLINEAR) {
            /* (Its tires slide at this speed: drag wins.) */
            expect(halfcar_destroy(sim), HALFCAR_OK, "destroy");
            continue;
        }
        /* The linear plant (no friction limit) from 149.9 m/s at full
         * torque meets the speed bound (150 m/s): refused, not returned. */
        state.qd[1] = 149.9;
        expect(halfcar_reset(sim, &state, 0.0), HALFCAR_OK, "reset to 149.9 m/s");
        HalfcarStatus st = HALFCAR_OK;
        int i = 0;
        for (; i < 100000 && st == HALFCAR_OK; i++) st = halfcar_step(sim, &full);
        expect(st, HALFCAR_OUT_OF_BOUNDS, "driving past 150 m/s");
        {
            char msg[512] = "";
            halfcar_last_error(msg, sizeof msg);
            check(strstr(msg, "qd.x_f") != NULL, "the step message names qd.x_f");
        }
        double out[HALFCAR_N_OUTPUTS];
        expect(halfcar_get_outputs(sim, out, HALFCAR_N_OUTPUTS), HALFCAR_OK, "outputs");
        for (size_t k = 0; k < HALFCAR_N_OUTPUTS; k++) check(isfinite(out[k]), "finite outputs");
        expect(halfcar_destroy(sim), HALFCAR_OK, "destroy");
    }

    /* A car thrown up 5 m pitching at 10 rad/s overturns: an event. */
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, NULL, NULL, 0, &sim), HALFCAR_OK,
           "create");
    if (sim == NULL) return;
    expect(halfcar_equilibrium(sim), HALFCAR_OK, "equilibrium");
    expect(halfcar_get_events(sim, &events), HALFCAR_OK, "events");
    check(events == 0, "no events at the equilibrium");
    expect(halfcar_get_state(sim, &state), HALFCAR_OK, "state");
    state.q[2] += 5.0;
    state.q[7] += 5.0;
    state.q[8] += 5.0;
    state.qd[0] = 10.0;
    expect(halfcar_reset(sim, &state, 0.0), HALFCAR_OK, "reset in the air");
    for (int i = 0; i < 300; i++) expect(halfcar_step(sim, &none), HALFCAR_OK, "flip step");
    expect(halfcar_get_events(sim, &events), HALFCAR_OK, "events");
    check(events & HALFCAR_EVENT_OVERTURNED, "the flip is an overturn event");
    expect(halfcar_get_events(NULL, &events), HALFCAR_NULL_POINTER, "events of NULL");
    expect(halfcar_destroy(sim), HALFCAR_OK, "destroy");
}

/* Names and units: every index has one, one past the end is NULL. */
static void names_and_units(void) {
    check(same(halfcar_coordinate_name(0), "theta_f"), "coordinate 0 is theta_f");
    check(same(halfcar_coordinate_name(2), "y_f"), "coordinate 2 is y_f");
    check(same(halfcar_coordinate_name(10), "beta_F"), "coordinate 10 is beta_F");
    check(same(halfcar_coordinate_unit(0), "rad"), "theta_f in rad");
    check(same(halfcar_coordinate_unit(1), "m"), "x_f in m");
    check(halfcar_coordinate_name(HALFCAR_NQ) == NULL, "no coordinate HALFCAR_NQ");
    check(halfcar_coordinate_unit(HALFCAR_NQ) == NULL, "no coordinate unit HALFCAR_NQ");
    check(same(halfcar_input_name(1), "T_R"), "input 1 is T_R");
    check(same(halfcar_input_unit(5), "m/s"), "eta_dot_R in m/s");
    check(halfcar_input_name(HALFCAR_NU) == NULL, "no input HALFCAR_NU");
    check(halfcar_input_unit(HALFCAR_NU) == NULL, "no input unit HALFCAR_NU");
    check(same(halfcar_channel_name(2), "speed"), "channel 2 is speed");
    check(same(halfcar_channel_unit(2), "m/s"), "speed in m/s");
    check(halfcar_channel_name(HALFCAR_N_OUTPUTS) == NULL, "no channel HALFCAR_N_OUTPUTS");
    check(halfcar_channel_unit((size_t)-1) == NULL, "no channel SIZE_MAX");
    for (size_t i = 0; i < HALFCAR_N_OUTPUTS; i++) {
        char name[64] = "";
        expect(halfcar_output_name(i, name, sizeof name), HALFCAR_OK, "output name");
        check(same(halfcar_channel_name(i), name), "channel name = output name");
        check(halfcar_channel_unit(i) != NULL, "every channel has a unit");
    }
    for (size_t i = 0; i < HALFCAR_NQ; i++)
        check(halfcar_coordinate_name(i) && halfcar_coordinate_unit(i), "every coordinate");
}

static void error_paths(void) {
    HalfcarSim *sim = NULL;
    HalfcarInput input = {{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}};
    HalfcarState state;
    char name[64];
    const char *bad_name[] = {"no_such_parameter"};
    const char *mass[] = {"m_f"};
    double one[] = {1.0};
    double negative[] = {-5.0};

    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, NULL, NULL, 0, NULL),
           HALFCAR_NULL_POINTER, "create with out = NULL");
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, NAN, NULL, NULL, 0, &sim),
           HALFCAR_NON_FINITE, "create with dt = NaN");
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, -1.0, NULL, NULL, 0, &sim),
           HALFCAR_INVALID_ARGUMENT, "create with dt < 0");
    expect(halfcar_create(7, 1e-3, NULL, NULL, 0, &sim), HALFCAR_INVALID_ARGUMENT,
           "create with an unknown kind");
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, bad_name, one, 1, &sim),
           HALFCAR_INVALID_PARAMETER, "create with an unknown parameter");
    {
        char msg[256] = "";
        halfcar_last_error(msg, sizeof msg);
        if (strstr(msg, "no_such_parameter") == NULL) {
            fprintf(stderr, "FAIL last error does not name the parameter: %s\n", msg);
            failures++;
        }
    }
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, mass, negative, 1, &sim),
           HALFCAR_INVALID_PARAMETER, "create with m_f < 0");
    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, NULL, one, 1, &sim),
           HALFCAR_NULL_POINTER, "create with names = NULL");
    if (sim != NULL) {
        fprintf(stderr, "FAIL a failed create left a handle\n");
        failures++;
    }
    expect(halfcar_step(NULL, &input), HALFCAR_NULL_POINTER, "step with sim = NULL");
    expect(halfcar_get_state(NULL, &state), HALFCAR_NULL_POINTER, "state with sim = NULL");
    expect(halfcar_equilibrium(NULL), HALFCAR_NULL_POINTER, "equilibrium with sim = NULL");
    expect(halfcar_output_name(HALFCAR_N_OUTPUTS, name, sizeof name), HALFCAR_INVALID_ARGUMENT,
           "output name past the end");
    expect(halfcar_output_name(0, name, 2), HALFCAR_BUFFER_TOO_SMALL, "output name, tiny buffer");
    halfcar_destroy(NULL);

    expect(halfcar_create(HALFCAR_PLANT_NONLINEAR, 1e-3, NULL, NULL, 0, &sim), HALFCAR_OK,
           "create with defaults");
    expect(halfcar_step(sim, NULL), HALFCAR_NULL_POINTER, "step with input = NULL");
    input.torque[1] = NAN;
    expect(halfcar_step(sim, &input), HALFCAR_NON_FINITE, "step with T_R = NaN");
    input.torque[1] = 1e9;
    expect(halfcar_step(sim, &input), HALFCAR_STEP_REFUSED, "step with T_R = 1e9");
    {
        double t = -1.0;
        expect(halfcar_time(sim, &t), HALFCAR_OK, "time");
        if (t != 0.0) {
            fprintf(stderr, "FAIL refused steps advanced time to %g\n", t);
            failures++;
        }
    }
    {
        double outputs[HALFCAR_N_OUTPUTS];
        expect(halfcar_get_outputs(sim, outputs, HALFCAR_N_OUTPUTS - 1),
               HALFCAR_BUFFER_TOO_SMALL, "outputs into a short array");
    }
    expect(halfcar_destroy(sim), HALFCAR_OK, "destroy");
    misuse_and_bounds();
    names_and_units();
}

int main(int argc, char **argv) {
    if (argc < 3 || argc % 2 != 1) {
        fprintf(stderr, "usage: %s nonlinear|linear STEPS [NAME VALUE]...\n", argv[0]);
        return 2;
    }
    HalfcarPlantKind kind =
        strcmp(argv[1], "linear") == 0 ? HALFCAR_PLANT_LINEAR : HALFCAR_PLANT_NONLINEAR;
    long steps = strtol(argv[2], NULL, 10);
    size_t count = (size_t)(argc - 3) / 2;
    const char *names[32];
    double values[32];
    if (count > 32) return 2;
    for (size_t i = 0; i < count; i++) {
        names[i] = argv[3 + 2 * i];
        values[i] = strtod(argv[4 + 2 * i], NULL);
    }

    error_paths();

    HalfcarSim *sim = NULL;
    expect(halfcar_create(kind, 1e-3, names, values, count, &sim), HALFCAR_OK, "create");
    if (sim == NULL) return 1;
    expect(halfcar_equilibrium(sim), HALFCAR_OK, "equilibrium");
    HalfcarInput input = {{0.0, 300.0}, {0.0, 0.0}, {0.0, 0.0}};
    for (long i = 0; i < steps; i++) {
        HalfcarStatus s = halfcar_step(sim, &input);
        if (s != HALFCAR_OK) {
            expect(s, HALFCAR_OK, "step");
            break;
        }
    }

    HalfcarState state;
    double outputs[HALFCAR_N_OUTPUTS];
    double time = 0.0;
    expect(halfcar_get_state(sim, &state), HALFCAR_OK, "get state");
    expect(halfcar_get_outputs(sim, outputs, HALFCAR_N_OUTPUTS), HALFCAR_OK, "get outputs");
    expect(halfcar_time(sim, &time), HALFCAR_OK, "time");
    printf("time %016" PRIx64 "\n", bits(time));
    for (int i = 0; i < HALFCAR_NQ; i++) printf("q%d %016" PRIx64 "\n", i, bits(state.q[i]));
    for (int i = 0; i < HALFCAR_NQ; i++) printf("qd%d %016" PRIx64 "\n", i, bits(state.qd[i]));
    for (int i = 0; i < HALFCAR_NS; i++) printf("s%d %016" PRIx64 "\n", i, bits(state.s[i]));
    for (size_t i = 0; i < HALFCAR_N_OUTPUTS; i++) {
        char name[64];
        expect(halfcar_output_name(i, name, sizeof name), HALFCAR_OK, "output name");
        printf("out.%s %016" PRIx64 "\n", name, bits(outputs[i]));
    }
    halfcar_destroy(sim);
    printf("failures %d\n", failures);
    return failures == 0 ? 0 : 1;
}
