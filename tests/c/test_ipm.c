/* test_ipm.c - C-level checks of the dense solver (run by tests/test_solver.py under the sanitizers):
 * a closed-form load sharing, NULL settings, a workspace copied with memcpy behaving as the original (FMU
 * states), bad input giving a status with a finite x, capacity, and a repeated problem warm-started at its
 * solution. Prints "ok" and exits 0 when all pass. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ipm.h"

static int failures = 0;
// clang-format off
#define CHECK(cond)                                                          \
    do {                                                                     \
        if (!(cond)) { printf("FAIL line %d: %s\n", __LINE__, #cond); failures++; } \
    } while (0)
// clang-format on

/* Three muscles (PCSA 2, 5, 11 cm^2, cost 1/PCSA^3) on one moment: f_i ~ sqrt(r_i / cost_i). */
static const double ARM[3] = {0.01, 0.03, 0.02}, PCSA[3] = {2.0, 5.0, 11.0};

static void problem(double A[3], double cost[3], double lo[3], double hi[3], double moment, double* b) {
    for (int i = 0; i < 3; i++) {
        A[i] = ARM[i];
        cost[i] = 1.0 / (PCSA[i] * PCSA[i] * PCSA[i]);
        lo[i] = 0.0;
        hi[i] = HUGE_VAL;
    }
    *b = moment;
}

static sm_ipm_work first, second; /* static: no allocation, as inside sm_data */

int main(void) {
    double A[3], cost[3], lo[3], hi[3], b, x[3] = {0, 0, 0};
    sm_ipm_info info;
    problem(A, cost, lo, hi, 30.0, &b);

    CHECK(sm_ipm_solve(&first, NULL, 3, 1, A, &b, cost, lo, hi, x, &info) == SM_IPM_CONVERGED);
    double shape[3], sum = 0.0;
    for (int i = 0; i < 3; i++) {
        shape[i] = sqrt(ARM[i] / cost[i]);
        sum += ARM[i] * shape[i];
    }
    for (int i = 0; i < 3; i++) CHECK(fabs(x[i] - shape[i] * b / sum) <= 1e-7 * x[i]);
    CHECK(info.residual <= 1e-9 * b && info.iterations > 0 && info.message[0] == '\0');

    /* a copy of the workspace (an FMU state) gives the same warm-started solve as the original, reusing the
     * multipliers the workspace kept */
    sm_ipm_settings settings;
    sm_ipm_default_settings(&settings);
    settings.warm_start = 2;
    memcpy(&second, &first, sizeof first);
    double x1[3], x2[3];
    memcpy(x1, x, sizeof x);
    memcpy(x2, x, sizeof x);
    b = 31.0;
    sm_ipm_info info1, info2;
    CHECK(sm_ipm_solve(&first, &settings, 3, 1, A, &b, cost, lo, hi, x1, &info1) == SM_IPM_CONVERGED);
    CHECK(sm_ipm_solve(&second, &settings, 3, 1, A, &b, cost, lo, hi, x2, &info2) == SM_IPM_CONVERGED);
    CHECK(memcmp(x1, x2, sizeof x1) == 0 && info1.iterations == info2.iterations);
    CHECK(memcmp(&first, &second, sizeof first) == 0);

    /* bad input: a status, a message and a finite x, never NaN */
    double nan_b = NAN, y[3] = {NAN, 1.0, NAN};
    CHECK(sm_ipm_solve(&first, NULL, 3, 1, A, &nan_b, cost, lo, hi, y, &info) == SM_IPM_BAD_INPUT);
    CHECK(strstr(info.message, "b[0]") != NULL);
    for (int i = 0; i < 3; i++) CHECK(isfinite(y[i]));
    CHECK(sm_ipm_solve(&first, NULL, 0, 1, A, &b, cost, lo, hi, y, &info) == SM_IPM_BAD_INPUT);
    CHECK(sm_ipm_solve(&first, NULL, 3, 1, A, &b, cost, lo, NULL, y, &info) == SM_IPM_BAD_INPUT);

    /* capacity: every muscle capped below what the moment needs */
    for (int i = 0; i < 3; i++) hi[i] = 100.0;
    b = 100.0;
    CHECK(sm_ipm_solve(&first, NULL, 3, 1, A, &b, cost, lo, hi, x, &info) == SM_IPM_INFEASIBLE);
    for (int i = 0; i < 3; i++) CHECK(isfinite(x[i]) && x[i] >= 0.0 && x[i] <= 100.0);

    /* a repeated problem, warm-started from its own solution and multipliers (a held posture): an active upper
     * bound (the strongest muscle capped), a lower bound away from 0; the start is already optimal */
    problem(A, cost, lo, hi, 30.0, &b);
    hi[2] = 200.0;
    lo[0] = 150.0;
    double x3[3] = {0, 0, 0}, again[3];
    CHECK(sm_ipm_solve(&first, NULL, 3, 1, A, &b, cost, lo, hi, x3, &info) == SM_IPM_CONVERGED);
    CHECK(fabs(x3[2] - 200.0) <= 1e-6 && fabs(x3[0] - 150.0) <= 1e-6); /* both bounds active */
    memcpy(again, x3, sizeof x3);
    CHECK(sm_ipm_solve(&first, &settings, 3, 1, A, &b, cost, lo, hi, again, &info1) == SM_IPM_CONVERGED);
    for (int i = 0; i < 3; i++) CHECK(isfinite(again[i]) && fabs(again[i] - x3[i]) <= 1e-6 * x3[2]);
    CHECK(info1.iterations <= 2 && fabs(info1.objective - info.objective) <= 1e-9 * info.objective);

    if (failures) return 1;
    printf("ok\n");
    return 0;
}
