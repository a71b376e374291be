/* fmu_variables.c - the FMU's variable table (see fmu_variables.h) and its GUID. */
#include <stdio.h>
#include <string.h>

#include "fmu_variables.h"

/* Flags become Booleans and counts and codes Integers (coded options: Enumerations of their items); everything
 * else is Real. */
#define FMU_TYPE_OF_(qty)                                                                                              \
    ((qty) == SM_QTY_FLAG ? FMU_BOOLEAN : ((qty) == SM_QTY_COUNT || (qty) == SM_QTY_ENUM) ? FMU_INTEGER : FMU_REAL)
#define FMU_PARAMETER_TYPE_(qty) ((qty) == SM_QTY_ENUM ? FMU_ENUMERATION : FMU_TYPE_OF_(qty))

// clang-format off
#define PARAMETER_ROW_(id, member, type, qty, def, lo, hi, items, desc) \
    {#member, desc, FMU_PARAMETER, FMU_PARAMETER_TYPE_(qty), qty, SM_OPT_##id, FMU_VR_PARAMETER + SM_OPT_##id, items, \
     FMU_PARAMETER_TYPE_(qty) == FMU_REAL, lo, hi},
#define INPUT_ROW_(id, name, qty, lo, hi, desc) \
    {name, desc, FMU_INPUT, FMU_REAL, qty, SM_IN_##id, FMU_VR_INPUT + SM_IN_##id, NULL, 1, lo, hi},
#define OUTPUT_ROW_(id, name, qty, desc) \
    {name, desc, FMU_OUTPUT, FMU_TYPE_OF_(qty), qty, SM_OUT_##id, FMU_VR_OUTPUT + SM_OUT_##id, NULL, 0, 0.0, 0.0},
// clang-format on

static const fmu_variable VARIABLES[] = {SM_OPTION_TABLE(PARAMETER_ROW_) SM_INPUT_TABLE(INPUT_ROW_)
                                             SM_OUTPUT_TABLE(OUTPUT_ROW_)};
enum { NVARIABLES = SM_NOPTION + SM_NIN + SM_NOUT };
typedef char variable_count_matches_[sizeof VARIABLES / sizeof VARIABLES[0] == NVARIABLES ? 1 : -1];
typedef char inputs_fit_their_range_[SM_NIN <= FMU_VR_OUTPUT - FMU_VR_INPUT && SM_NOPTION < FMU_VR_INPUT ? 1 : -1];

#define LOG_ROW_(id, name, desc) {name, desc},
static const struct {
    const char *name, *description;
} LOG_CATEGORIES[FMU_NLOG] = {FMU_LOG_TABLE(LOG_ROW_)};

int fmu_variable_count(void) { return NVARIABLES; }

const fmu_variable* fmu_variable_at(int i) { return i >= 0 && i < NVARIABLES ? &VARIABLES[i] : NULL; }

const fmu_variable* fmu_variable_by_vr(unsigned vr) {
    if (vr >= FMU_VR_OUTPUT && vr - FMU_VR_OUTPUT < (unsigned)SM_NOUT)
        return &VARIABLES[SM_NOPTION + SM_NIN + (vr - FMU_VR_OUTPUT)];
    if (vr >= FMU_VR_INPUT && vr - FMU_VR_INPUT < (unsigned)SM_NIN) return &VARIABLES[SM_NOPTION + (vr - FMU_VR_INPUT)];
    if (vr >= FMU_VR_PARAMETER && vr - FMU_VR_PARAMETER < (unsigned)SM_NOPTION)
        return &VARIABLES[vr - FMU_VR_PARAMETER];
    return NULL;
}

int fmu_enumeration_size(const fmu_variable* v) {
    if (!v->items || !*v->items) return 0;
    int n = 1;
    for (const char* s = v->items; *s; s++) n += *s == ' ';
    return n;
}

const char* fmu_log_category_name(int c) { return c >= 0 && c < FMU_NLOG ? LOG_CATEGORIES[c].name : NULL; }
const char* fmu_log_category_description(int c) {
    return c >= 0 && c < FMU_NLOG ? LOG_CATEGORIES[c].description : NULL;
}

/* ---- GUID ---------------------------------------------------------------------------------------------- */
typedef struct {
    unsigned long long a, b;
} hash128;

static void hash_bytes(hash128* h, const void* data, size_t n) {
    /* two FNV-1a 64-bit streams with different offsets, enough to tell variable tables apart */
    const unsigned char* s = data;
    for (size_t i = 0; i < n; i++) {
        h->a = (h->a ^ s[i]) * 1099511628211ull;
        h->b = (h->b ^ (unsigned char)(s[i] + 0x5b)) * 1099511628211ull;
    }
}
static void hash_string(hash128* h, const char* s) { hash_bytes(h, s ? s : "", s ? strlen(s) + 1 : 1); }
static void hash_int(hash128* h, long v) {
    char buf[32];
    hash_string(h, (snprintf(buf, sizeof buf, "%ld", v), buf));
}

void fmu_guid(char out[39]) {
    hash128 h = {14695981039346656037ull, 1469598103934665603ull};
    hash_string(&h, FMU_MODEL_IDENTIFIER);
    hash_string(&h, sm_version());
    for (int i = 0; i < NVARIABLES; i++) {
        const fmu_variable* v = &VARIABLES[i];
        hash_string(&h, v->name);
        hash_string(&h, v->items);
        hash_int(&h, (long)v->vr);
        hash_int(&h, v->causality);
        hash_int(&h, v->type);
        hash_int(&h, v->quantity);
    }
    snprintf(out, 39, "{%08llx-%04llx-%04llx-%04llx-%012llx}", h.a >> 32, (h.a >> 16) & 0xffffull, h.a & 0xffffull,
             h.b >> 48, h.b & 0xffffffffffffull);
}
