/* profile_frames.c - the native per-frame pipeline alone, for a profiler (no Python): N frames through sm_run
 * for the 50th-percentile male, static, with a 20 N hand load: random arm postures (the distribution of
 * benchmarks/geometry_stage.py: plane -60..150 deg, elevation 0..160, elbow 0..140; every frame far from the
 * last), the reach of benchmarks/fmu_throughput.py (100 Hz: elevation 5 -> 90 deg and elbow 90 -> 10 deg in
 * plane 90 deg over 1 s, minimum jerk, then held), or the shift of benchmarks/long_recording.py (100 Hz, every
 * coordinate and the load moving; without its 0.3 deg noise, which the analysis's 6 Hz filter takes out). Built and run by benchmarks/profile_core.py.
 *
 *     profile_frames N [random|reach|shift] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "shoulder.h"

static double uniform(unsigned long long* s, double lo, double hi) { /* xorshift64*: reproducible, no libc rand */
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return lo + (hi - lo) * (double)((*s * 2685821657736338717ULL) >> 11) / 9007199254740992.0;
}

static double wave(double t, double period, double phase) {
    return sin(2.0 * 3.14159265358979323846 * t / period + phase);
}

int main(int argc, char** argv) {
    const int n = argc > 1 ? atoi(argv[1]) : 1000;
    const int reach = argc > 2 && strcmp(argv[2], "reach") == 0, shift = argc > 2 && strcmp(argv[2], "shift") == 0;
    const double deg = 3.14159265358979323846 / 180.0;
    sm_options opt;
    sm_model* model = NULL;
    sm_data* data = NULL;
    char err[256];
    unsigned long long seed = 88172645463325252ULL;
    sm_default_options(&opt);
    opt.stature = 1.755;
    opt.mass = 80.0;
    opt.dynamics = 0;
    if (n < 1 || sm_model_create(&opt, &model, err, sizeof err) != SM_OK || sm_data_create(model, &data) != SM_OK) {
        fprintf(stderr, "profile_frames: cannot set up the model (%s)\n", err);
        return 2;
    }
    sm_input* in = calloc((size_t)n, sizeof *in);
    double* out = calloc((size_t)n * SM_NOUT, sizeof *out);
    int* status = calloc((size_t)n, sizeof *status);
    if (!in || !out || !status) return 2;
    for (int i = 0; i < n; i++) {
        if (shift) { /* long_recording.shift_motion's waves */
            const double t = i / 100.0;
            in[i].q[SM_IN_TRUNK_FLEXION] = (15 + 10 * wave(t, 60, 0)) * deg;
            in[i].q[SM_IN_TRUNK_LATERAL_BEND] = 5 * wave(t, 45, 0) * deg;
            in[i].q[SM_IN_TRUNK_AXIAL_ROTATION] = 10 * wave(t, 30, 0) * deg;
            in[i].q[SM_IN_PLANE_OF_ELEVATION] = (60 + 30 * wave(t, 11, 0)) * deg;
            in[i].q[SM_IN_ELEVATION] = (55 + 35 * wave(t, 4, 0) + 8 * wave(t, 37, 0)) * deg;
            in[i].q[SM_IN_AXIAL_ROTATION] = 20 * wave(t, 7, 0) * deg;
            in[i].q[SM_IN_ELBOW_FLEXION] = (65 + 40 * wave(t, 4, 1.0)) * deg;
            in[i].q[SM_IN_FOREARM_PRONATION] = 30 * wave(t, 9, 0) * deg;
            in[i].q[SM_IN_WRIST_FLEXION] = 15 * wave(t, 5, 0) * deg;
            in[i].q[SM_IN_WRIST_DEVIATION] = 5 * wave(t, 13, 0) * deg;
        } else if (reach) {
            const double s = i < 100 ? i / 100.0 : 1.0, blend = s * s * s * (10 - 15 * s + 6 * s * s);
            in[i].q[SM_IN_PLANE_OF_ELEVATION] = 90.0 * deg;
            in[i].q[SM_IN_ELEVATION] = (5.0 + 85.0 * blend) * deg;
            in[i].q[SM_IN_ELBOW_FLEXION] = (90.0 - 80.0 * blend) * deg;
        } else {
            in[i].q[SM_IN_PLANE_OF_ELEVATION] = uniform(&seed, -60, 150) * deg;
            in[i].q[SM_IN_ELEVATION] = uniform(&seed, 0, 160) * deg;
            in[i].q[SM_IN_ELBOW_FLEXION] = uniform(&seed, 0, 140) * deg;
        }
        in[i].hand_force[2] = shift ? -(10.0 + 40.0 * (0.5 + 0.5 * sin(1.7 * floor(i / 6000.0)))) : -20.0;
    }
    sm_run(model, data, n, in, out, status);
    int bad = 0;
    for (int i = 0; i < n; i++) bad += status[i] >= SM_DISCARD;
    printf("%d frames, %d discarded\n", n, bad);
    free(in);
    free(out);
    free(status);
    sm_data_free(data);
    sm_model_free(model);
    return 0;
}
