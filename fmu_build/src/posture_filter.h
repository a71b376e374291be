/* posture_filter.h - causal first and second time derivatives of the posture inputs (docs/fmu.md).
 *
 * The FMU sees one posture sample per communication point. With a cut-off fc > 0 each coordinate drives a
 * continuous 2nd-order Butterworth low-pass y'' + sqrt(2) w y' + w^2 y = w^2 u (w = 2 pi fc), integrated
 * exactly between samples for an input that varies linearly from one sample to the next; the derivatives
 * are the filter's y' and y''. With fc = 0 they are those of the parabola through the last three samples.
 * Angles are unwrapped (a step across +-180 deg is a small step). Flat: saved with the FMU state. */
#ifndef POSTURE_FILTER_H
#define POSTURE_FILTER_H

#include "shoulder.h"

typedef struct {
    int samples;        /* samples taken since the reset, at most 3 counted */
    double t[2];        /* times of the last two samples, newest first */
    double u[2][SM_NQ]; /* their unwrapped posture */
    double y[SM_NQ];    /* low-pass state: output and its rate */
    double yd[SM_NQ];
} posture_filter;

void posture_filter_reset(posture_filter* f);

/* Takes the sample q (rad) at time t (after the previous sample) and writes the derivative estimates at t.
 * A time not after the previous sample restarts the filter (zero derivatives). */
void posture_filter_update(posture_filter* f, double cutoff_hz, double t, const double q[SM_NQ], double qd[SM_NQ],
                           double qdd[SM_NQ]);

#endif /* POSTURE_FILTER_H */
