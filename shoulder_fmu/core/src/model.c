/* model.c - model and data lifetime, the variable tables, and the per-frame pipeline. */
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include "sm_internal.h"

/* ---- variable tables ----------------------------------------------------------------------------------- */
typedef struct {
    const char* name;
    int quantity;
    double min, max;
    const char* description;
} input_info;
typedef struct {
    const char* name;
    int quantity;
    const char* description;
} output_info;
#define SM_IN_ROW_(id, name, qty, lo, hi, desc) {name, qty, lo, hi, desc},
#define SM_OUT_ROW_(id, name, qty, desc)        {name, qty, desc},
static const input_info INPUTS[SM_NIN] = {SM_INPUT_TABLE(SM_IN_ROW_)};
static const output_info OUTPUTS[SM_NOUT] = {SM_OUTPUT_TABLE(SM_OUT_ROW_)};

int sm_input_count(void) { return SM_NIN; }
const char* sm_input_name(int i) { return i >= 0 && i < SM_NIN ? INPUTS[i].name : NULL; }
int sm_input_quantity(int i) { return i >= 0 && i < SM_NIN ? INPUTS[i].quantity : -1; }
double sm_input_min(int i) { return i >= 0 && i < SM_NIN ? INPUTS[i].min : 0.0; }
double sm_input_max(int i) { return i >= 0 && i < SM_NIN ? INPUTS[i].max : 0.0; }
const char* sm_input_description(int i) { return i >= 0 && i < SM_NIN ? INPUTS[i].description : NULL; }
int sm_output_count(void) { return SM_NOUT; }
const char* sm_output_name(int i) { return i >= 0 && i < SM_NOUT ? OUTPUTS[i].name : NULL; }
int sm_output_quantity(int i) { return i >= 0 && i < SM_NOUT ? OUTPUTS[i].quantity : -1; }
const char* sm_output_description(int i) { return i >= 0 && i < SM_NOUT ? OUTPUTS[i].description : NULL; }
const char* sm_version(void) { return SM_VERSION; }
int sm_problem_unknowns(void) { return SM_NX; }
int sm_input_doubles(void) { return SM_NINPUT_DOUBLES; }
int sm_problem_equations(void) { return SM_NEQ; }

/* ---- quantities, girdle angles, articulations ----------------------------------------------------------- */
typedef struct {
    const char *name, *unit, *table_unit, *suffix;
    double factor;
    const char* fmi_type;
    int base[4], integer;
} quantity_info;
// clang-format off
#define SM_QUANTITY_ROW_(id, unit, table_unit, suffix, factor, fmi_type, kg, m, s, rad, integer) \
    {#id, unit, table_unit, suffix, factor, fmi_type, {kg, m, s, rad}, integer},
// clang-format on
static const quantity_info QUANTITIES[SM_NQUANTITY] = {SM_QUANTITY_TABLE(SM_QUANTITY_ROW_)};
#undef SM_QUANTITY_ROW_
#define SM_NAME_OF_3_(id, name, desc) name,
#define SM_NAME_OF_2_(id, name)       name,
static const char* const GIRDLE_NAMES[SM_NGIRDLE] = {SM_GIRDLE_TABLE(SM_NAME_OF_3_)};
static const char* const ARTICULATION_NAMES[SM_NARTICULATION] = {SM_ARTICULATION_TABLE(SM_NAME_OF_2_)};

static int is_quantity(int q) { return q >= 0 && q < SM_NQUANTITY; }
int sm_quantity_count(void) { return SM_NQUANTITY; }
const char* sm_quantity_name(int q) { return is_quantity(q) ? QUANTITIES[q].name : NULL; }
const char* sm_quantity_unit(int q) { return is_quantity(q) ? QUANTITIES[q].unit : NULL; }
const char* sm_quantity_table_unit(int q) { return is_quantity(q) ? QUANTITIES[q].table_unit : NULL; }
const char* sm_quantity_suffix(int q) { return is_quantity(q) ? QUANTITIES[q].suffix : NULL; }
double sm_quantity_factor(int q) { return is_quantity(q) ? QUANTITIES[q].factor : 0.0; }
const char* sm_quantity_fmi_type(int q) { return is_quantity(q) ? QUANTITIES[q].fmi_type : NULL; }
int sm_quantity_base_exponent(int q, int base) {
    return is_quantity(q) && base >= 0 && base < 4 ? QUANTITIES[q].base[base] : 0;
}
int sm_quantity_integer(int q) { return is_quantity(q) ? QUANTITIES[q].integer : 0; }
const char* sm_girdle_name(int i) { return i >= 0 && i < SM_NGIRDLE ? GIRDLE_NAMES[i] : NULL; }
const char* sm_articulation_name(int i) { return i >= 0 && i < SM_NARTICULATION ? ARTICULATION_NAMES[i] : NULL; }

/* ---- options ------------------------------------------------------------------------------------------- */
typedef struct {
    const char* name;
    size_t offset;
    int type, quantity;
    double def, min, max;
    const char *items, *description;
} option_info;
#define SM_OPTION_TYPE_double 0
#define SM_OPTION_TYPE_int    1
// clang-format off
#define SM_OPTION_ROW_(id, member, type, qty, def, lo, hi, items, desc) \
    {#member, offsetof(sm_options, member), SM_OPTION_TYPE_##type, qty, def, lo, hi, items, desc},
// clang-format on
static const option_info OPTIONS[SM_NOPTION] = {SM_OPTION_TABLE(SM_OPTION_ROW_)};
#undef SM_OPTION_ROW_

static int is_option(int i) { return i >= 0 && i < SM_NOPTION; }
int sm_option_count(void) { return SM_NOPTION; }
const char* sm_option_name(int i) { return is_option(i) ? OPTIONS[i].name : NULL; }
int sm_option_type(int i) { return is_option(i) ? OPTIONS[i].type : -1; }
int sm_option_quantity(int i) { return is_option(i) ? OPTIONS[i].quantity : -1; }
double sm_option_default(int i) { return is_option(i) ? OPTIONS[i].def : 0.0; }
double sm_option_min(int i) { return is_option(i) ? OPTIONS[i].min : 0.0; }
double sm_option_max(int i) { return is_option(i) ? OPTIONS[i].max : 0.0; }
const char* sm_option_items(int i) { return is_option(i) ? OPTIONS[i].items : NULL; }
const char* sm_option_description(int i) { return is_option(i) ? OPTIONS[i].description : NULL; }
size_t sm_options_size(void) { return sizeof(sm_options); }

double sm_option_get(const sm_options* o, int i) {
    if (!is_option(i)) return 0.0;
    const char* at = (const char*)o + OPTIONS[i].offset;
    return OPTIONS[i].type == SM_OPTION_TYPE_int ? *(const int*)at : *(const double*)at;
}

void sm_option_set(sm_options* o, int i, double v) {
    if (!is_option(i)) return;
    char* at = (char*)o + OPTIONS[i].offset;
    if (OPTIONS[i].type == SM_OPTION_TYPE_double)
        *(double*)at = v;
    else
        *(int*)at = OPTIONS[i].quantity == SM_QTY_FLAG ? v != 0.0 : (int)v;
}

void sm_default_options(sm_options* o) {
    memset(o, 0, sizeof *o);
    for (int i = 0; i < SM_NOPTION; i++) sm_option_set(o, i, OPTIONS[i].def);
}

/* "0 (male) or 1 (female)" for the items "male female" */
static void describe_items(const char* items, char* out, size_t n) {
    size_t used = 0;
    out[0] = '\0';
    for (int value = 0; *items && used < n; value++) {
        const size_t len = strcspn(items, " ");
        const int more = items[len] != '\0';
        const int w = snprintf(out + used, n - used, "%s%d (%.*s)",
                               value == 0 ? ""
                               : more     ? ", "
                                          : " or ",
                               value, (int)len, items);
        used += w > 0 ? (size_t)w : 0;
        items += len + more;
    }
}

sm_status sm_check_options(const sm_options* o, char* err, size_t n) {
    char scratch[8];
    if (!err || n == 0) {
        err = scratch;
        n = sizeof scratch;
    }
    err[0] = '\0';
    for (int i = 0; i < SM_NOPTION; i++) {
        const option_info* x = &OPTIONS[i];
        const double v = sm_option_get(o, i);
        if (isfinite(v) && v >= x->min && v <= x->max) continue;
        if (x->type == SM_OPTION_TYPE_int) {
            char expected[128] = "0 or 1";
            if (x->items) describe_items(x->items, expected, sizeof expected);
            snprintf(err, n, "%s = %d: expected %s", x->name, (int)v, expected);
            return SM_ERROR;
        }
        const quantity_info* q = &QUANTITIES[x->quantity];
        const char* space = q->table_unit[0] ? " " : "";
        snprintf(err, n, "%s = %g%s%s is outside the supported range %g-%g%s%s%s", x->name, v * q->factor, space,
                 q->table_unit, x->min * q->factor, x->max * q->factor, space, q->table_unit,
                 i == SM_OPT_STATURE && isfinite(v) && v > 100 ? " (it looks like centimetres: give metres)" : "");
        return SM_ERROR;
    }
    return SM_OK;
}

sm_status sm_model_create(const sm_options* opt, sm_model** out, char* err, size_t errlen) {
    char scratch[8];
    if (!err || errlen == 0) {
        err = scratch;
        errlen = sizeof scratch;
    }
    err[0] = '\0';
    *out = NULL;
    if (sm_check_options(opt, err, errlen) != SM_OK) return SM_ERROR;
    sm_model* m = calloc(1, sizeof *m);
    if (!m) {
        snprintf(err, errlen, "out of memory");
        return SM_ERROR;
    }
    m->opt = *opt;
    sm_scale_subject(m);
    if (sm_scale_geometry(m, err, errlen) != SM_OK) {
        free(m);
        return SM_ERROR;
    }
    sm_scale_strength(m);
    *out = m;
    return SM_OK;
}

void sm_model_free(sm_model* m) { free(m); }
const sm_options* sm_model_options(const sm_model* m) { return &m->opt; }
const sm_segment* sm_model_segment(const sm_model* m, int s) { return s >= 0 && s < SM_NSEG ? &m->seg[s] : NULL; }

/* ---- data ---------------------------------------------------------------------------------------------- */
sm_status sm_data_create(const sm_model* m, sm_data** out) {
    (void)m;
    *out = calloc(1, sizeof **out);
    return *out ? SM_OK : SM_ERROR;
}
void sm_data_free(sm_data* d) { free(d); }
size_t sm_data_size(void) { return sizeof(sm_data); }
void sm_data_reset(sm_data* d) { memset(d, 0, sizeof *d); }
const char* sm_data_message(const sm_data* d) { return d->message; }

void sm_report(sm_data* d, sm_status s, const char* fmt, ...) {
    if ((int)s <= d->status && d->message[0]) return;
    if ((int)s > d->status) d->status = s;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(d->message, sizeof d->message, fmt, ap);
    va_end(ap);
}

/* ---- one frame ----------------------------------------------------------------------------------------- */

/* Mirror image x -> -x: positions and forces flip x; moments (axial vectors) flip y and z; in the trunk
 * angles lateral bend and axial rotation change sign. The left arm is computed as the mirrored right arm. */
static void mirror_force(double v[3]) { v[0] = -v[0]; }
static void mirror_moment(double v[3]) {
    v[1] = -v[1];
    v[2] = -v[2];
}

sm_status sm_check_input(const sm_model* m, sm_data* d, const sm_input* in) {
    const double* v = (const double*)in;
    const int girdle_at = (int)offsetof(sm_input, girdle) / (int)sizeof(double);
    for (int i = 0; i < SM_NINPUT_DOUBLES; i++) {
        if (isfinite(v[i])) continue;
        if (i < girdle_at) {
            const int k = i < SM_NIN ? i : (i - SM_NIN) % SM_NQ;
            const char* what = i < SM_NIN ? "" : (i < SM_NIN + SM_NQ ? " rate" : " acceleration");
            sm_report(d, SM_ERROR, "input %s%s is not a finite number", INPUTS[k].name, what);
        } else if (i < girdle_at + 3 * SM_NGIRDLE) {
            const int j = i - girdle_at;
            sm_report(d, SM_ERROR, "measured girdle %s%s is not a finite number", GIRDLE_NAMES[j % SM_NGIRDLE],
                      j < SM_NGIRDLE ? "" : (j < 2 * SM_NGIRDLE ? " rate" : " acceleration"));
        } else {
            sm_report(d, SM_ERROR, "girdle_measured is not a finite number");
        }
        return SM_ERROR;
    }
    if (in->girdle_measured != 0.0 && in->girdle_measured != 1.0) {
        sm_report(d, SM_ERROR, "girdle_measured = %g: expected 0 (the shoulder rhythm) or 1 (measured)",
                  in->girdle_measured);
        return SM_ERROR;
    }
    for (int k = 0; in->girdle_measured == 1.0 && k < SM_NGIRDLE; k++) {
        if (fabs(in->girdle[k]) > SM_PI) {
            sm_report(d, SM_DISCARD, "measured girdle %s = %g deg is outside [-180, 180] deg", GIRDLE_NAMES[k],
                      in->girdle[k] * 180.0 / SM_PI);
            return SM_DISCARD;
        }
    }
    for (int i = 0; i < SM_NIN; i++) {
        if (v[i] < INPUTS[i].min || v[i] > INPUTS[i].max) {
            const double s = QUANTITIES[INPUTS[i].quantity].factor;
            const char* u = QUANTITIES[INPUTS[i].quantity].table_unit;
            sm_report(d, SM_DISCARD, "input %s = %g %s is outside the supported range [%g, %g] %s", INPUTS[i].name,
                      v[i] * s, u, INPUTS[i].min * s, INPUTS[i].max * s, u);
            return SM_DISCARD;
        }
    }
    d->in = *in;
    if (m->opt.side == SM_LEFT) {
        const int flip[2] = {SM_IN_TRUNK_LATERAL_BEND, SM_IN_TRUNK_AXIAL_ROTATION};
        for (int k = 0; k < 2; k++) {
            d->in.q[flip[k]] = -d->in.q[flip[k]];
            d->in.qd[flip[k]] = -d->in.qd[flip[k]];
            d->in.qdd[flip[k]] = -d->in.qdd[flip[k]];
        }
        mirror_force(d->in.hand_force);
        mirror_moment(d->in.hand_moment);
    }
    return SM_OK;
}

static void put3(double* out, int at, const double v[3], int mirror_as_moment, int left) {
    double w[3];
    v3_copy(w, v);
    if (left) {
        if (mirror_as_moment)
            mirror_moment(w);
        else
            mirror_force(w);
    }
    out[at] = w[0];
    out[at + 1] = w[1];
    out[at + 2] = w[2];
}

void sm_write_outputs(const sm_model* m, const sm_data* d, double* out) {
    const int L = m->opt.side == SM_LEFT;
    static const int LOAD_AT[SM_NJOINT] = {SM_OUT_WRIST_FORCE_X, SM_OUT_ELBOW_FORCE_X, SM_OUT_SHOULDER_FORCE_X};
    out[SM_OUT_FRAME_STATUS] = d->status;
    put3(out, SM_OUT_GH_POSITION_X, d->gh, 0, L);
    put3(out, SM_OUT_ELBOW_POSITION_X, d->elbow, 0, L);
    put3(out, SM_OUT_WRIST_POSITION_X, d->wrist, 0, L);
    put3(out, SM_OUT_GRIP_POSITION_X, d->grip, 0, L);
    put3(out, SM_OUT_SC_POSITION_X, d->sc, 0, L);
    put3(out, SM_OUT_AC_POSITION_X, d->ac, 0, L);
    for (int k = 0; k < SM_NGIRDLE; k++) out[SM_OUT_CLAVICLE_PROTRACTION + k] = d->girdle[k]; /* anatomical angles */
    for (int j = 0; j < SM_NJOINT; j++) {
        /* the four xyz groups of a joint follow each other: force, moment, static force, static moment */
        put3(out, LOAD_AT[j], d->joint_force[j], 0, L);
        put3(out, LOAD_AT[j] + 3, d->joint_moment[j], 1, L);
        put3(out, LOAD_AT[j] + 6, d->joint_static_force[j], 0, L);
        put3(out, LOAD_AT[j] + 9, d->joint_static_moment[j], 1, L);
    }
    sm_force_outputs(m, d, out);
}

/* Every stage of a frame up to the load-sharing problem (drawn: see sm_muscle_geometry); on bad input the
 * outputs hold only the status. */
static sm_status prepare_frame(const sm_model* m, sm_data* d, const sm_input* in, int drawn) {
    d->status = SM_OK;
    d->message[0] = '\0';
    if (sm_check_input(m, d, in) != SM_OK) return (sm_status)d->status;
    sm_kinematics(m, d);
    sm_muscle_geometry(m, d, drawn);
    sm_external_loads(m, d);
    return (sm_status)d->status;
}

/* The rest of a prepared frame: the load sharing and the outputs (only the status for a discarded frame). */
static sm_status solve_frame(const sm_model* m, sm_data* d, double* out) {
    memset(out, 0, SM_NOUT * sizeof(double));
    if (d->status >= SM_DISCARD) {
        out[SM_OUT_FRAME_STATUS] = d->status;
        return (sm_status)d->status;
    }
    sm_solve_forces(m, d);
    sm_write_outputs(m, d, out);
    return (sm_status)d->status;
}

static sm_status step(const sm_model* m, sm_data* d, const sm_input* in, double* out, int drawn) {
    prepare_frame(m, d, in, drawn);
    return solve_frame(m, d, out);
}

sm_status sm_step(const sm_model* m, sm_data* d, const sm_input* in, double* out) { return step(m, d, in, out, 0); }

sm_status sm_frame_problem(const sm_model* m, sm_data* d, const sm_input* in, int relax_capacity, double* A, double* b,
                           double* cost, double* lo, double* hi) {
    if (prepare_frame(m, d, in, 0) >= SM_DISCARD) return (sm_status)d->status;
    sm_assemble(m, d);
    if (relax_capacity) sm_relax_capacity(d);
    memcpy(A, d->A, sizeof d->A);
    memcpy(b, d->b, sizeof d->b);
    memcpy(cost, d->cost, sizeof d->cost);
    memcpy(lo, d->lo, sizeof d->lo);
    memcpy(hi, d->hi, sizeof d->hi);
    return (sm_status)d->status;
}

sm_status sm_frame_solution(const sm_model* m, sm_data* d, const double* x, int solver_status, int iterations,
                            int capacity_exceeded, double* out) {
    memset(out, 0, SM_NOUT * sizeof(double));
    d->capacity_exceeded = capacity_exceeded;
    sm_accept_solution(m, d, x, solver_status, iterations);
    sm_write_outputs(m, d, out);
    return (sm_status)d->status;
}

sm_status sm_run(const sm_model* m, sm_data* d, int n, const sm_input* in, double* out, int* status) {
    int worst = SM_OK;
    for (int i = 0; i < n; i++) {
        const sm_status s = sm_step(m, d, &in[i], out + (size_t)i * SM_NOUT);
        if (status) status[i] = s;
        if ((int)s > worst) worst = s;
    }
    return (sm_status)worst;
}

/* ---- sm_run in two stages ---------------------------------------------------------------------------------- */
/* What a prepared frame hands to the load sharing: the sm_data fields that sm_solve_forces and sm_write_outputs
 * read (the other fields the first stage writes are its own working state: the geometry's warm start, the
 * paths, lengths and moment arms the wrenches come from, the segments' motion the joint loads come from). A field
 * missing here would be stale in the second stage's instance: tests/test_core_stages.py compares with sm_run. */
// clang-format off
#define SM_PREPARED_FIELDS(X)                                                                                          \
    X(body_R) X(sc) X(ac) X(gh) X(elbow) X(wrist) X(grip) X(girdle) X(muscle_wrench) X(ligament_point)                \
    X(ligament_dir) X(st_point) X(st_normal) X(glenoid_R) X(elbow_axis) X(joint_force) X(joint_moment)                \
    X(joint_static_force) X(joint_static_moment) X(status) X(message)
// clang-format on
#define SM_PREPARED_FIELD_(name) {offsetof(sm_data, name), sizeof(((sm_data*)0)->name)},
static const struct {
    size_t offset, size;
} PREPARED_FIELDS[] = {SM_PREPARED_FIELDS(SM_PREPARED_FIELD_)};
#undef SM_PREPARED_FIELD_
enum { NPREPARED_FIELD = sizeof PREPARED_FIELDS / sizeof PREPARED_FIELDS[0] };
#define SM_PREPARED_SIZE_(name) +sizeof(((sm_data*)0)->name)
enum { PREPARED_SIZE = 0 SM_PREPARED_FIELDS(SM_PREPARED_SIZE_) };
#undef SM_PREPARED_SIZE_

size_t sm_prepared_size(void) { return PREPARED_SIZE; }

sm_status sm_run_prepare(const sm_model* m, sm_data* d, int n, const sm_input* in, void* prepared) {
    int worst = SM_OK;
    for (int i = 0; i < n; i++) {
        const sm_status s = prepare_frame(m, d, &in[i], 0);
        if ((int)s > worst) worst = s;
        char* to = (char*)prepared + (size_t)i * PREPARED_SIZE;
        for (int k = 0; k < NPREPARED_FIELD; k++) {
            memcpy(to, (const char*)d + PREPARED_FIELDS[k].offset, PREPARED_FIELDS[k].size);
            to += PREPARED_FIELDS[k].size;
        }
    }
    return (sm_status)worst;
}

sm_status sm_run_solve(const sm_model* m, sm_data* d, int n, const void* prepared, double* out, int* status) {
    int worst = SM_OK;
    for (int i = 0; i < n; i++) {
        const char* from = (const char*)prepared + (size_t)i * PREPARED_SIZE;
        for (int k = 0; k < NPREPARED_FIELD; k++) {
            memcpy((char*)d + PREPARED_FIELDS[k].offset, from, PREPARED_FIELDS[k].size);
            from += PREPARED_FIELDS[k].size;
        }
        const sm_status s = solve_frame(m, d, out + (size_t)i * SM_NOUT);
        if (status) status[i] = s;
        if ((int)s > worst) worst = s;
    }
    return (sm_status)worst;
}

/* ---- geometry out ----------------------------------------------------------------------------------------- */
typedef struct {
    const char* name;
    size_t offset;
    int type;
    int dim[3];
    const char* description;
} geometry_field;
#define SM_TYPE_double 0
#define SM_TYPE_int    1
#define SM_GEOMETRY_ROW_(type, name, d0, d1, d2, desc)                                                                 \
    {#name, offsetof(sm_geometry, name), SM_TYPE_##type, {d0, d1, d2}, desc},
static const geometry_field GEOMETRY_FIELDS[] = {SM_GEOMETRY_TABLE(SM_GEOMETRY_ROW_)};
#undef SM_GEOMETRY_ROW_
enum { NGEOMETRY_FIELD = sizeof GEOMETRY_FIELDS / sizeof GEOMETRY_FIELDS[0] };
/* every sm_geometry field has the size of the sm_data field of the same name */
// clang-format off
#define SM_GEOMETRY_SIZE_CHECK_(type, name, d0, d1, d2, desc) \
    typedef char name##_has_the_size_of_its_sm_data_field[sizeof(((sm_data*)0)->name) == sizeof(((sm_geometry*)0)->name) ? 1 : -1];
// clang-format on
SM_GEOMETRY_TABLE(SM_GEOMETRY_SIZE_CHECK_)
#undef SM_GEOMETRY_SIZE_CHECK_

int sm_geometry_field_count(void) { return NGEOMETRY_FIELD; }
const char* sm_geometry_field_name(int i) { return i >= 0 && i < NGEOMETRY_FIELD ? GEOMETRY_FIELDS[i].name : NULL; }
size_t sm_geometry_field_offset(int i) { return i >= 0 && i < NGEOMETRY_FIELD ? GEOMETRY_FIELDS[i].offset : 0; }
int sm_geometry_field_type(int i) { return i >= 0 && i < NGEOMETRY_FIELD ? GEOMETRY_FIELDS[i].type : -1; }
int sm_geometry_field_dim(int i, int axis) {
    return i >= 0 && i < NGEOMETRY_FIELD && axis >= 0 && axis < 3 ? GEOMETRY_FIELDS[i].dim[axis] : 0;
}
const char* sm_geometry_field_description(int i) {
    return i >= 0 && i < NGEOMETRY_FIELD ? GEOMETRY_FIELDS[i].description : NULL;
}
size_t sm_geometry_size(void) { return sizeof(sm_geometry); }

/* Left side: the data hold the mirrored right arm; mirror every point, direction and frame back. */
static void mirror_points(double* v, int n) {
    for (int k = 0; k < n; k++) v[3 * k] = -v[3 * k];
}
static void mirror_axial(double* v, int n) {
    for (int k = 0; k < n; k++) {
        v[3 * k + 1] = -v[3 * k + 1];
        v[3 * k + 2] = -v[3 * k + 2];
    }
}
static void mirror_frames(double* R, int n) {
    for (int k = 0; k < n; k++)
        for (int c = 0; c < 3; c++) R[9 * k + c] = -R[9 * k + c];
}

static void copy_geometry(const sm_model* m, const sm_data* d, sm_geometry* g) {
#define SM_GEOMETRY_COPY_(type, name, d0, d1, d2, desc) memcpy(g->name, d->name, sizeof g->name);
    SM_GEOMETRY_TABLE(SM_GEOMETRY_COPY_)
#undef SM_GEOMETRY_COPY_
    if (m->opt.side != SM_LEFT) return;
    mirror_frames(g->body_R, SM_NBODY);
    mirror_frames(g->glenoid_R, 1);
    mirror_points(g->body_p, SM_NBODY);
    mirror_axial(g->body_omega, SM_NBODY);
    mirror_points(g->sc, 1);
    mirror_points(g->ac, 1);
    mirror_points(g->gh, 1);
    mirror_points(g->elbow, 1);
    mirror_points(g->wrist, 1);
    mirror_points(g->glenoid_centre, 1);
    mirror_axial(g->elbow_axis, 1); /* a rotation axis: moment_arm . elbow_axis keeps its sign (flexion) */
    mirror_points(g->muscle_point, SM_NMUSCLE * 2);
    mirror_points(g->muscle_dir, SM_NMUSCLE * 2);
    mirror_points(g->muscle_path, SM_NMUSCLE * SM_MAXPATH);
    mirror_axial(g->moment_arm, SM_NMUSCLE * SM_NARTICULATION);
    for (int k = 0; k < SM_NMUSCLE * SM_NEQBODY; k++) {
        mirror_points(g->muscle_wrench + 6 * k, 1);
        mirror_axial(g->muscle_wrench + 6 * k + 3, 1);
    }
    mirror_points(g->ligament_point, SM_NLIGAMENT * 2);
    mirror_points(g->ligament_dir, SM_NLIGAMENT * 2);
    mirror_points(g->st_point, SM_NCONTACT);
    mirror_points(g->st_normal, SM_NCONTACT);
}

sm_status sm_run_geometry(const sm_model* m, sm_data* d, int n, const sm_input* in, double* out, int* status,
                          sm_geometry* geometry) {
    double scratch[SM_NOUT];
    int worst = SM_OK;
    for (int i = 0; i < n; i++) {
        const sm_status s = step(m, d, &in[i], out ? out + (size_t)i * SM_NOUT : scratch, 1);
        if (status) status[i] = s;
        if ((int)s > worst) worst = s;
        if (s >= SM_DISCARD)
            memset(&geometry[i], 0, sizeof geometry[i]);
        else
            copy_geometry(m, d, &geometry[i]);
    }
    return (sm_status)worst;
}

#define SM_MUSCLE_NAME_(id, name) name,
static const char* const MUSCLE_NAMES[SM_NMUSCLE] = {SM_MUSCLE_TABLE(SM_MUSCLE_NAME_)};
#undef SM_MUSCLE_NAME_
#define SM_LIGAMENT_NAME_(id, name) name,
static const char* const LIGAMENT_NAMES[SM_NLIGAMENT] = {SM_LIGAMENT_TABLE(SM_LIGAMENT_NAME_)};
#undef SM_LIGAMENT_NAME_
static const char* const BODY_NAMES[SM_NBODY] = {"thorax", "clavicle", "scapula", "humerus", "forearm", "hand"};

const char* sm_muscle_name(int i) { return i >= 0 && i < SM_NMUSCLE ? MUSCLE_NAMES[i] : NULL; }
int sm_muscle_body(const sm_model* m, int i, int end) {
    return i >= 0 && i < SM_NMUSCLE && (end == 0 || end == 1) ? m->muscle_body[i][end] : -1;
}
double sm_muscle_pcsa(const sm_model* m, int i) { return i >= 0 && i < SM_NMUSCLE ? m->muscle_pcsa[i] : 0.0; }
const char* sm_ligament_name(int i) { return i >= 0 && i < SM_NLIGAMENT ? LIGAMENT_NAMES[i] : NULL; }
int sm_ligament_body(const sm_model* m, int i, int end) {
    return i >= 0 && i < SM_NLIGAMENT && (end == 0 || end == 1) ? m->ligament_body[i][end] : -1;
}
const char* sm_body_name(int body) { return body >= 0 && body < SM_NBODY ? BODY_NAMES[body] : NULL; }
