/* Drives halfcar through its C ABI: the error paths first, then the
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
    halfcar_destroy(sim);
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
