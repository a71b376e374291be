/* fmu_host.c - a minimal FMI 2.0 Co-Simulation master, no Python: dlopens an extracted FMU's binary, finds
 * the variables in its modelDescription.xml, and co-simulates a task table (SPEC 5.1 CSV) through it.
 *
 *     fmu_host FMU_DIR TASK.csv [-o OUT.csv] [--repeat N] [--set NAME=VALUE]...
 *
 * Frame k's inputs are set at t_k, then fmi2DoStep(t_k, t_{k+1} - t_k), then the outputs are read: row k of
 * OUT.csv is frame k (SI units, FMU names). Halfway it saves, serializes and restores the FMU state (a no-op
 * for the results). --repeat runs the task N times (fmi2Reset between) and prints
 * the median time per frame. Exit codes: 0 ok, 1 an FMI call failed, 2 bad arguments or files.
 * Built by tests/test_fmu.py: cc -std=c99 -Wall -Wextra -Werror -pedantic fmu_host.c -ldl; for Windows (the
 * binaries/win64 DLL, run under Wine in the tests) with zig cc -target x86_64-windows-gnu. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

/* The platform: loading the FMU's binary and a monotonic clock. */
#ifdef _WIN32
#include <windows.h>
#define strtok_r        strtok_s /* the same contract */
#define PLATFORM_BINARY "win64/%s.dll"
typedef HMODULE library_handle;
static library_handle open_library(const char* path) {
    char native[4096]; /* LoadLibrary wants backslashes */
    snprintf(native, sizeof native, "%s", path);
    for (char* p = native; *p; p++)
        if (*p == '/') *p = '\\';
    return LoadLibraryA(native);
}
static void* library_symbol(library_handle h, const char* name) {
    const FARPROC f = GetProcAddress(h, name);
    void* p;
    memcpy(&p, &f, sizeof p);
    return p;
}
static const char* library_error(void) {
    static char message[64];
    snprintf(message, sizeof message, "Windows error %lu", (unsigned long)GetLastError());
    return message;
}
static void close_library(library_handle h) { FreeLibrary(h); }
static double seconds_now(void) {
    LARGE_INTEGER frequency, count;
    QueryPerformanceFrequency(&frequency);
    QueryPerformanceCounter(&count);
    return (double)count.QuadPart / (double)frequency.QuadPart;
}
#else
#include <dlfcn.h>
#define PLATFORM_BINARY "linux64/%s.so"
typedef void* library_handle;
static library_handle open_library(const char* path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void* library_symbol(library_handle h, const char* name) { return dlsym(h, name); }
static const char* library_error(void) { return dlerror(); }
static void close_library(library_handle h) { dlclose(h); }
static double seconds_now(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}
#endif

#define PI 3.14159265358979323846

// clang-format off
#define FMI_FUNCTIONS(X)                                                                                      \
    X(GetTypesPlatform) X(GetVersion) X(SetDebugLogging) X(Instantiate) X(FreeInstance) X(SetupExperiment)    \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(GetInteger)       \
    X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) X(GetFMUstate)             \
    X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate)      \
    X(GetDirectionalDerivative) X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)
// clang-format on

#define FIELD_(f) fmi2##f##TYPE* f;
typedef struct {
    FMI_FUNCTIONS(FIELD_)
} fmi2_api;
#undef FIELD_

enum { VAR_REAL, VAR_INTEGER, VAR_BOOLEAN, VAR_ENUMERATION };
typedef struct {
    char name[128];
    char causality[16];
    unsigned vr;
    int type;
} variable;

typedef struct {
    variable* vars;
    int nvars;
    char guid[64];
    char identifier[64];
} description;

typedef struct {
    int ncol, nrow;
    int* input_of;  /* per column: index into vars, or -1 for time_s */
    double* factor; /* per column: to SI */
    double* values; /* nrow x ncol */
} task_table;

static int fail(int code, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    fputs("fmu_host: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return code;
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s %s status %d] ", name, category, (int)status);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static char* read_file(const char* path) {
    FILE* f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char* s = malloc((size_t)n + 1);
    if (s && fread(s, 1, (size_t)n, f) != (size_t)n) {
        free(s);
        s = NULL;
    }
    if (s) s[n] = '\0';
    fclose(f);
    return s;
}

/* Copies the value of attribute `key` found in [start, end) into out. */
static int attribute(const char* start, const char* end, const char* key, char* out, size_t size) {
    char pattern[64];
    snprintf(pattern, sizeof pattern, " %s=\"", key);
    const char* p = strstr(start, pattern);
    if (!p || p >= end) return 0;
    p += strlen(pattern);
    const char* q = strchr(p, '"');
    if (!q || q >= end || (size_t)(q - p) >= size) return 0;
    memcpy(out, p, (size_t)(q - p));
    out[q - p] = '\0';
    return 1;
}

static int read_description(const char* dir, description* d) {
    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char* xml = read_file(path);
    if (!xml) return fail(2, "cannot read %s", path);
    const char* root = strstr(xml, "<fmiModelDescription");
    const char* cs = strstr(xml, "<CoSimulation");
    if (!root || !cs || !attribute(root, strchr(root, '>'), "guid", d->guid, sizeof d->guid) ||
        !attribute(cs, strchr(cs, '>'), "modelIdentifier", d->identifier, sizeof d->identifier)) {
        free(xml);
        return fail(2, "%s: no guid or CoSimulation modelIdentifier", path);
    }
    int capacity = 0;
    for (const char* p = xml; (p = strstr(p, "<ScalarVariable")) != NULL; p++) capacity++;
    d->vars = calloc((size_t)capacity + 1, sizeof(variable));
    d->nvars = 0;
    for (const char* p = xml; d->vars && (p = strstr(p, "<ScalarVariable")) != NULL; p++) {
        variable* v = &d->vars[d->nvars];
        const char* end = strchr(p, '>');
        char vr[32];
        if (!end || !attribute(p, end, "name", v->name, sizeof v->name) ||
            !attribute(p, end, "valueReference", vr, sizeof vr) ||
            !attribute(p, end, "causality", v->causality, sizeof v->causality)) {
            free(xml);
            return fail(2, "%s: a ScalarVariable without name, valueReference or causality", path);
        }
        v->vr = (unsigned)strtoul(vr, NULL, 10);
        const char* type = end + strspn(end + 1, " \t\r\n") + 1;
        v->type = strncmp(type, "<Real", 5) == 0      ? VAR_REAL
                  : strncmp(type, "<Integer", 8) == 0 ? VAR_INTEGER
                  : strncmp(type, "<Boolean", 8) == 0 ? VAR_BOOLEAN
                                                      : VAR_ENUMERATION;
        d->nvars++;
    }
    free(xml);
    return d->vars ? 0 : fail(2, "out of memory");
}

static int find_variable(const description* d, const char* name) {
    for (int i = 0; i < d->nvars; i++)
        if (strcmp(d->vars[i].name, name) == 0) return i;
    return -1;
}

/* A task table: columns time_s and <input>_<unit> with unit deg, N or Nm. */
static int read_task(const char* path, const description* d, task_table* t) {
    char* text = read_file(path);
    if (!text) return fail(2, "cannot read %s", path);
    memset(t, 0, sizeof *t);
    char* save = NULL;
    char* line = strtok_r(text, "\r\n", &save);
    if (!line) {
        free(text);
        return fail(2, "%s: empty file", path);
    }
    t->ncol = 1;
    for (const char* p = line; *p; p++) t->ncol += *p == ',';
    t->input_of = calloc((size_t)t->ncol, sizeof(int));
    t->factor = calloc((size_t)t->ncol, sizeof(double));
    int k = 0, time_column = -1;
    for (char *save2 = NULL, *name = strtok_r(line, ",", &save2); name && t->input_of;
         name = strtok_r(NULL, ",", &save2), k++) {
        char stem[128];
        snprintf(stem, sizeof stem, "%s", name);
        char* suffix = strrchr(stem, '_');
        t->factor[k] = 1.0;
        if (strcmp(name, "time_s") == 0) {
            t->input_of[k] = -1;
            time_column = k;
            continue;
        }
        if (suffix && strcmp(suffix, "_deg") == 0)
            t->factor[k] = PI / 180.0;
        else if (!suffix || (strcmp(suffix, "_N") != 0 && strcmp(suffix, "_Nm") != 0)) {
            free(text);
            return fail(2, "%s: column %s: expected time_s or an input with the unit suffix _deg, _N or _Nm", path,
                        name);
        }
        *suffix = '\0';
        t->input_of[k] = find_variable(d, stem);
        if (t->input_of[k] < 0 || strcmp(d->vars[t->input_of[k]].causality, "input") != 0) {
            free(text);
            return fail(2, "%s: column %s is not an input of the FMU", path, name);
        }
    }
    if (time_column != 0) {
        free(text);
        return fail(2, "%s: the first column must be time_s", path);
    }
    int capacity = 16;
    t->values = malloc((size_t)capacity * (size_t)t->ncol * sizeof(double));
    while (t->values && (line = strtok_r(NULL, "\r\n", &save)) != NULL) {
        if (t->nrow == capacity) {
            capacity *= 2;
            double* grown = realloc(t->values, (size_t)capacity * (size_t)t->ncol * sizeof(double));
            if (!grown) break;
            t->values = grown;
        }
        char* p = line;
        for (k = 0; k < t->ncol; k++) {
            char* end;
            const double v = strtod(p, &end);
            if (end == p || !isfinite(v) || (*end != ',' && *end != '\0')) {
                free(text);
                return fail(2, "%s: line %d, column %d: expected a finite number", path, t->nrow + 2, k + 1);
            }
            t->values[t->nrow * t->ncol + k] = v * t->factor[k];
            p = end + (*end == ',');
        }
        t->nrow++;
    }
    free(text);
    if (!t->values) return fail(2, "out of memory");
    return t->nrow > 0 ? 0 : fail(2, "%s: no frames", path);
}

static int check(fmi2Status s, const char* what) {
    if (s == fmi2OK || s == fmi2Warning) return 0;
    return fail(1, "%s returned status %d", what, (int)s);
}

static int set_inputs(const fmi2_api* fmi, fmi2Component c, const description* d, const task_table* t, int row) {
    for (int k = 1; k < t->ncol; k++) {
        const fmi2ValueReference vr = d->vars[t->input_of[k]].vr;
        if (check(fmi->SetReal(c, &vr, 1, &t->values[row * t->ncol + k]), "fmi2SetReal")) return 1;
    }
    return 0;
}

/* Saves the FMU state, serializes and deserializes it, restores it and frees both copies: a no-op for the
 * results that runs the state functions (under valgrind in the tests). */
static int restore_saved_state(const fmi2_api* fmi, fmi2Component c) {
    fmi2FMUstate saved = NULL, copy = NULL;
    size_t size = 0;
    int code = check(fmi->GetFMUstate(c, &saved), "fmi2GetFMUstate") ||
               check(fmi->SerializedFMUstateSize(c, saved, &size), "fmi2SerializedFMUstateSize");
    fmi2Byte* bytes = code ? NULL : malloc(size);
    code = code || !bytes || check(fmi->SerializeFMUstate(c, saved, bytes, size), "fmi2SerializeFMUstate") ||
           check(fmi->DeSerializeFMUstate(c, bytes, size, &copy), "fmi2DeSerializeFMUstate") ||
           check(fmi->SetFMUstate(c, copy), "fmi2SetFMUstate");
    free(bytes);
    if (saved) fmi->FreeFMUstate(c, &saved);
    if (copy) fmi->FreeFMUstate(c, &copy);
    return code;
}

/* One run of the task; out (may be NULL) receives the outputs. Returns seconds per frame or -1. */
static double simulate(const fmi2_api* fmi, fmi2Component c, const description* d, const task_table* t, int nset,
                       char** settings, FILE* out) {
    const double t0 = t->values[0];
    if (check(fmi->SetupExperiment(c, fmi2False, 0.0, t0, fmi2False, 0.0), "fmi2SetupExperiment")) return -1;
    for (int i = 0; i < nset; i++) {
        char name[128];
        snprintf(name, sizeof name, "%s", settings[i]);
        char* eq = strchr(name, '=');
        const int v = eq ? (*eq = '\0', find_variable(d, name)) : -1;
        if (v < 0) {
            fail(2, "--set %s: expected NAME=VALUE with a variable of the FMU", settings[i]);
            return -1;
        }
        const double value = atof(eq + 1);
        const fmi2ValueReference vr = d->vars[v].vr;
        const fmi2Integer integer = (fmi2Integer)value;
        const fmi2Boolean boolean = value != 0.0;
        const fmi2Status s = d->vars[v].type == VAR_REAL      ? fmi->SetReal(c, &vr, 1, &value)
                             : d->vars[v].type == VAR_BOOLEAN ? fmi->SetBoolean(c, &vr, 1, &boolean)
                                                              : fmi->SetInteger(c, &vr, 1, &integer);
        if (check(s, "setting a parameter")) return -1;
    }
    if (check(fmi->EnterInitializationMode(c), "fmi2EnterInitializationMode")) return -1;
    if (set_inputs(fmi, c, d, t, 0)) return -1;
    if (check(fmi->ExitInitializationMode(c), "fmi2ExitInitializationMode")) return -1;
    const double start = seconds_now();
    for (int row = 0; row < t->nrow; row++) {
        const double time = t->values[row * t->ncol];
        const double next = row + 1 < t->nrow ? t->values[(row + 1) * t->ncol]
                            : row > 0         ? 2 * time - t->values[(row - 1) * t->ncol]
                                              : time + 1.0;
        if (set_inputs(fmi, c, d, t, row) || check(fmi->DoStep(c, time, next - time, fmi2True), "fmi2DoStep"))
            return -1;
        if (row == t->nrow / 2 && restore_saved_state(fmi, c)) return -1;
        if (out) fprintf(out, "%.17g", time);
        for (int i = 0; i < d->nvars; i++) {
            const variable* v = &d->vars[i];
            if (strcmp(v->causality, "output") != 0) continue;
            double value = 0.0;
            fmi2Integer integer = 0;
            fmi2Boolean boolean = 0;
            fmi2Status s = v->type == VAR_REAL      ? fmi->GetReal(c, &v->vr, 1, &value)
                           : v->type == VAR_BOOLEAN ? fmi->GetBoolean(c, &v->vr, 1, &boolean)
                                                    : fmi->GetInteger(c, &v->vr, 1, &integer);
            if (check(s, "getting an output")) return -1;
            if (v->type == VAR_BOOLEAN) value = boolean;
            if (v->type == VAR_INTEGER || v->type == VAR_ENUMERATION) value = integer;
            if (out) fprintf(out, ",%.17g", value);
        }
        if (out) fputc('\n', out);
    }
    const double elapsed = seconds_now() - start;
    if (check(fmi->Terminate(c), "fmi2Terminate")) return -1;
    return elapsed / t->nrow;
}

static int compare_doubles(const void* a, const void* b) {
    const double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

int main(int argc, char** argv) {
    if (argc < 3) return fail(2, "usage: fmu_host FMU_DIR TASK.csv [-o OUT.csv] [--repeat N] [--set NAME=VALUE]...");
    const char* output_path = NULL;
    int repeat = 1, nset = 0;
    char** settings = calloc((size_t)argc, sizeof(char*));
    for (int i = 3; i < argc && settings; i++) {
        if (strcmp(argv[i], "-o") == 0 && i + 1 < argc)
            output_path = argv[++i];
        else if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (strcmp(argv[i], "--set") == 0 && i + 1 < argc)
            settings[nset++] = argv[++i];
        else {
            free(settings);
            return fail(2, "unknown argument %s", argv[i]);
        }
    }
    description d = {0};
    task_table t = {0};
    int code = read_description(argv[1], &d);
    if (!code) code = read_task(argv[2], &d, &t);
    char library[4096];
    char binary[128];
    snprintf(binary, sizeof binary, PLATFORM_BINARY, d.identifier);
    snprintf(library, sizeof library, "%s/binaries/%s", argv[1], binary);
    library_handle handle = code ? NULL : open_library(library);
    if (!code && !handle) code = fail(2, "cannot load %s: %s", library, library_error());
    fmi2_api fmi;
    // clang-format off
#define LOAD_(f)                                                                            \
    if (!code && !(*(void**)&fmi.f = library_symbol(handle, "fmi2" #f))) code = fail(1, "%s lacks fmi2" #f, library);
    // clang-format on
    FMI_FUNCTIONS(LOAD_)
#undef LOAD_
    fmi2Component c = NULL;
    if (!code) {
        const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
        c = fmi.Instantiate("host", fmi2CoSimulation, d.guid, "", &callbacks, fmi2False, fmi2False);
        if (!c) code = fail(1, "fmi2Instantiate failed");
    }
    FILE* out = NULL;
    if (!code && output_path && !(out = fopen(output_path, "w"))) code = fail(2, "cannot write %s", output_path);
    if (out) {
        fputs("time", out);
        for (int i = 0; i < d.nvars; i++)
            if (strcmp(d.vars[i].causality, "output") == 0) fprintf(out, ",%s", d.vars[i].name);
        fputc('\n', out);
    }
    double* seconds = calloc((size_t)(repeat > 0 ? repeat : 1), sizeof(double));
    for (int r = 0; !code && r < repeat; r++) {
        if (r > 0 && check(fmi.Reset(c), "fmi2Reset")) code = 1;
        if (!code && (seconds[r] = simulate(&fmi, c, &d, &t, nset, settings, r == 0 ? out : NULL)) < 0) code = 1;
    }
    if (!code && repeat > 1) {
        qsort(seconds, (size_t)repeat, sizeof(double), compare_doubles);
        printf("fmu_host: %d frames x %d runs: median %.3f us per frame (set inputs, fmi2DoStep, get outputs)\n",
               t.nrow, repeat, 1e6 * seconds[repeat / 2]);
    }
    if (c) fmi.FreeInstance(c);
    if (out && fclose(out) != 0) code = fail(2, "cannot write %s", output_path);
    if (handle) close_library(handle);
    free(seconds);
    free(settings);
    free(d.vars);
    free(t.input_of);
    free(t.factor);
    free(t.values);
    return code;
}
