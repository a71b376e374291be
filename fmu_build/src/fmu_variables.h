/* fmu_variables.h - the FMU's variables: one table read by the FMI functions (fmi2_functions.c) and by the
 * modelDescription.xml generator (fmu_describe.c), so the binary and its description cannot disagree.
 *
 * The parameters, inputs and outputs are the core's SM_OPTION_TABLE, SM_INPUT_TABLE and SM_OUTPUT_TABLE: their
 * names are the FMU names (SI units), the options' defaults the start values. Value references are stable
 * ranges: a parameter keeps its reference when outputs are added to the core. */
#ifndef FMU_VARIABLES_H
#define FMU_VARIABLES_H

#include "shoulder.h"

#define FMU_MODEL_IDENTIFIER "ShoulderModel"

enum { FMU_PARAMETER = 0, FMU_INPUT, FMU_OUTPUT };                           /* causality */
enum { FMU_REAL = 0, FMU_INTEGER, FMU_BOOLEAN, FMU_ENUMERATION, FMU_NTYPE }; /* FMI type */

/* Inputs start at 0: upright trunk, arm hanging, elbow straight, no hand load. */
#define FMU_INPUT_START 0.0

/* Value reference ranges (each type has its own in FMI 2.0; ours are unique across types anyway). */
#define FMU_VR_PARAMETER 1u
#define FMU_VR_INPUT     100u
#define FMU_VR_OUTPUT    1000u

/* X(ID, name, description). The first three are the status categories; errors, discards and warnings are
 * logged unless switched off with fmi2SetDebugLogging, the call trace only when logging is on. */
// clang-format off
#define FMU_LOG_TABLE(X)                                                                                    \
    X(ERROR, "logStatusError", "errors: bad arguments, illegal call sequences, invalid parameters")        \
    X(DISCARD, "logStatusDiscard", "discarded steps: inputs outside the model's supported range")          \
    X(WARNING, "logStatusWarning", "warnings of the model for a frame (e.g. capacity exceeded)")           \
    X(CALLS, "logFmiCalls", "a trace of every FMI function call")
// clang-format on
#define FMU_LOG_ID_(id, name, desc) FMU_LOG_##id,
enum { FMU_LOG_TABLE(FMU_LOG_ID_) FMU_NLOG };
#undef FMU_LOG_ID_

typedef struct {
    const char* name;
    const char* description;
    int causality;     /* FMU_PARAMETER, FMU_INPUT, FMU_OUTPUT */
    int type;          /* FMU_REAL ... FMU_ENUMERATION */
    int quantity;      /* sm_quantity: unit and declared type */
    int index;         /* in its own table: option, input or output index of the core */
    unsigned vr;       /* value reference */
    const char* items; /* enumerations: item names in value order (0, 1, ...), space separated */
    int has_range;     /* inputs and Real parameters: min and max of the core's supported domain */
    double min, max;
} fmu_variable;

int fmu_variable_count(void);
const fmu_variable* fmu_variable_at(int i);          /* in modelDescription order; NULL outside */
const fmu_variable* fmu_variable_by_vr(unsigned vr); /* NULL for an unknown value reference */
int fmu_enumeration_size(const fmu_variable* v);     /* number of items */
const char* fmu_log_category_name(int category);
const char* fmu_log_category_description(int category);

/* GUID of the variable table: a hash of every variable's name, reference, causality, type and unit and
 * of the core's version, in GUID form. The generator writes it, fmi2Instantiate compares with it. */
void fmu_guid(char out[39]);

#endif /* FMU_VARIABLES_H */
