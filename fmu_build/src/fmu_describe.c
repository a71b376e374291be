/* fmu_describe.c - writes the FMU's modelDescription.xml from the variable table (fmu_variables.h), the same
 * table the binary is built with. Run by the CMake build:
 *
 *     fmu_describe OUTPUT.xml [SOURCE_FILE ...]     (the C files shipped in sources/, for SourceFiles)
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_variables.h"

static const char* const TYPE_ELEMENTS[FMU_NTYPE] = {"Real", "Integer", "Boolean", "Enumeration"};
static const char* const CAUSALITIES[] = {"parameter", "input", "output"};

/* The quantity of a Real variable with a unit (its declared type), else -1. */
static int real_quantity(const fmu_variable* v) {
    return v->type == FMU_REAL && sm_quantity_fmi_type(v->quantity) ? v->quantity : -1;
}

static int quantity_used(int q) {
    for (int i = 0; i < fmu_variable_count(); i++)
        if (real_quantity(fmu_variable_at(i)) == q) return 1;
    return 0;
}

/* A display unit where the table unit is not the SI unit (deg for rad, N/cm2 for Pa). */
static int has_display_unit(int q) { return sm_quantity_factor(q) != 1.0; }

/* Enumeration type name: the variable's name capitalised (sex -> Sex). */
static void enumeration_type(const fmu_variable* v, char out[64]) {
    snprintf(out, 64, "%s", v->name);
    if (out[0] >= 'a' && out[0] <= 'z') out[0] = (char)(out[0] - 'a' + 'A');
}

static void xml_text(FILE* f, const char* s) {
    for (; *s; s++) {
        switch (*s) {
        case '&': fputs("&amp;", f); break;
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '"': fputs("&quot;", f); break;
        default: fputc(*s, f);
        }
    }
}

static void write_items(FILE* f, const fmu_variable* v) {
    char name[64];
    int value = 0;
    for (const char* s = v->items; *s; value++) {
        size_t n = strcspn(s, " ");
        snprintf(name, sizeof name, "%.*s", (int)n, s);
        fprintf(f, "        <Item name=\"%s\" value=\"%d\"/>\n", name, value);
        s += n;
        while (*s == ' ') s++;
    }
}

static void write_type_definitions(FILE* f) {
    fputs("  <TypeDefinitions>\n", f);
    for (int q = 0; q < sm_quantity_count(); q++) {
        if (!quantity_used(q)) continue;
        const char* type = sm_quantity_fmi_type(q);
        fprintf(f, "    <SimpleType name=\"%s\">\n      <Real quantity=\"%s\" unit=\"%s\"", type, type,
                sm_quantity_unit(q));
        if (has_display_unit(q)) fprintf(f, " displayUnit=\"%s\"", sm_quantity_table_unit(q));
        fputs("/>\n    </SimpleType>\n", f);
    }
    for (int i = 0; i < fmu_variable_count(); i++) {
        const fmu_variable* v = fmu_variable_at(i);
        if (v->type != FMU_ENUMERATION) continue;
        char type[64];
        enumeration_type(v, type);
        fprintf(f, "    <SimpleType name=\"%s\">\n      <Enumeration>\n", type);
        write_items(f, v);
        fputs("      </Enumeration>\n    </SimpleType>\n", f);
    }
    fputs("  </TypeDefinitions>\n", f);
}

/* One unit per quantity: the SI unit with its base-unit exponents and, if any, its display unit. */
static void write_unit_definitions(FILE* f) {
    static const char* const BASE[4] = {"kg", "m", "s", "rad"};
    fputs("  <UnitDefinitions>\n", f);
    for (int q = 0; q < sm_quantity_count(); q++) {
        if (!quantity_used(q)) continue;
        fprintf(f, "    <Unit name=\"%s\">\n      <BaseUnit", sm_quantity_unit(q));
        for (int b = 0; b < 4; b++)
            if (sm_quantity_base_exponent(q, b)) fprintf(f, " %s=\"%d\"", BASE[b], sm_quantity_base_exponent(q, b));
        fputs("/>\n", f);
        if (has_display_unit(q))
            fprintf(f, "      <DisplayUnit name=\"%s\" factor=\"%.17g\"/>\n", sm_quantity_table_unit(q),
                    sm_quantity_factor(q));
        fputs("    </Unit>\n", f);
    }
    fputs("  </UnitDefinitions>\n", f);
}

static int write_variable(FILE* f, const fmu_variable* v, const sm_options* defaults) {
    fprintf(f, "    <ScalarVariable name=\"%s\" valueReference=\"%u\" description=\"", v->name, v->vr);
    xml_text(f, v->description);
    const char* variability = v->causality == FMU_PARAMETER ? "fixed" : v->type == FMU_REAL ? "continuous" : "discrete";
    fprintf(f, "\" causality=\"%s\" variability=\"%s\"", CAUSALITIES[v->causality], variability);
    if (v->causality == FMU_PARAMETER) fputs(" initial=\"exact\"", f);
    if (v->causality == FMU_OUTPUT) fputs(" initial=\"calculated\"", f);
    fprintf(f, ">\n      <%s", TYPE_ELEMENTS[v->type]);
    if (real_quantity(v) >= 0) fprintf(f, " declaredType=\"%s\"", sm_quantity_fmi_type(v->quantity));
    if (v->type == FMU_ENUMERATION) {
        char type[64];
        enumeration_type(v, type);
        fprintf(f, " declaredType=\"%s\"", type);
    }
    if (v->causality != FMU_OUTPUT) {
        const double start = v->causality == FMU_PARAMETER ? sm_option_get(defaults, v->index) : FMU_INPUT_START;
        if (v->has_range && !(v->min <= start && start <= v->max)) {
            fprintf(stderr, "fmu_describe: the start value of %s is outside its range\n", v->name);
            return 0;
        }
        if (v->type == FMU_BOOLEAN)
            fprintf(f, " start=\"%s\"", start != 0.0 ? "true" : "false");
        else if (v->type == FMU_REAL)
            fprintf(f, " start=\"%.17g\"", start);
        else
            fprintf(f, " start=\"%d\"", (int)start);
    }
    if (v->has_range) fprintf(f, " min=\"%.17g\" max=\"%.17g\"", v->min, v->max);
    fputs("/>\n    </ScalarVariable>\n", f);
    return 1;
}

/* Every output depends on every input (and, at initialization, on the parameters); "dependent" is the
 * safe kind for a nonlinear model. Indices are 1-based positions in ModelVariables. */
static void write_unknowns(FILE* f, const char* element, int with_parameters) {
    fprintf(f, "    <%s>\n", element);
    for (int i = 0; i < fmu_variable_count(); i++) {
        if (fmu_variable_at(i)->causality != FMU_OUTPUT) continue;
        fprintf(f, "      <Unknown index=\"%d\" dependencies=\"", i + 1);
        int n = 0;
        for (int k = 0; k < fmu_variable_count(); k++) {
            const int c = fmu_variable_at(k)->causality;
            if (c == FMU_INPUT || (with_parameters && c == FMU_PARAMETER)) fprintf(f, n++ ? " %d" : "%d", k + 1);
        }
        fputs("\" dependenciesKind=\"", f);
        for (int k = 0; k < n; k++) fputs(k ? " dependent" : "dependent", f);
        fputs("\"/>\n", f);
    }
    fprintf(f, "    </%s>\n", element);
}

int main(int argc, char** argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: fmu_describe OUTPUT.xml [SOURCE_FILE ...]\n");
        return 2;
    }
    FILE* f = fopen(argv[1], "w");
    if (!f) {
        fprintf(stderr, "fmu_describe: cannot write %s\n", argv[1]);
        return 1;
    }
    char guid[39];
    fmu_guid(guid);
    sm_options defaults;
    sm_default_options(&defaults);

    fputs("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n", f);
    fprintf(f,
            "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"%s\" guid=\"%s\"\n"
            "  description=\"Dickerson, Chaffin &amp; Hughes (2007) musculoskeletal shoulder model: posture and hand "
            "load in; external joint loads, muscle, ligament and joint contact forces out\"\n"
            "  version=\"%s\" license=\"Apache-2.0\" generationTool=\"shoulder-fmu fmu_describe %s\"\n"
            "  variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n",
            FMU_MODEL_IDENTIFIER, guid, sm_version(), sm_version());
    fprintf(
        f,
        "  <CoSimulation modelIdentifier=\"%s\" needsExecutionTool=\"false\" "
        "canHandleVariableCommunicationStepSize=\"true\"\n"
        "    canInterpolateInputs=\"true\" maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\"\n"
        "    canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\"\n"
        "    canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\">\n",
        FMU_MODEL_IDENTIFIER);
    if (argc > 2) {
        fputs("    <SourceFiles>\n", f);
        for (int i = 2; i < argc; i++) fprintf(f, "      <File name=\"%s\"/>\n", argv[i]);
        fputs("    </SourceFiles>\n", f);
    }
    fputs("  </CoSimulation>\n", f);
    write_unit_definitions(f);
    write_type_definitions(f);
    fputs("  <LogCategories>\n", f);
    for (int c = 0; c < FMU_NLOG; c++) {
        fprintf(f, "    <Category name=\"%s\" description=\"", fmu_log_category_name(c));
        xml_text(f, fmu_log_category_description(c));
        fputs("\"/>\n", f);
    }
    fputs("  </LogCategories>\n", f);
    fputs("  <DefaultExperiment startTime=\"0\" stopTime=\"1\" stepSize=\"0.01\"/>\n", f);
    fputs("  <ModelVariables>\n", f);
    int ok = 1;
    for (int i = 0; i < fmu_variable_count(); i++) {
        fprintf(f, "    <!-- index %d -->\n", i + 1);
        ok &= write_variable(f, fmu_variable_at(i), &defaults);
    }
    fputs("  </ModelVariables>\n  <ModelStructure>\n", f);
    write_unknowns(f, "Outputs", 0);
    write_unknowns(f, "InitialUnknowns", 1);
    fputs("  </ModelStructure>\n</fmiModelDescription>\n", f);
    if (fclose(f) != 0 || !ok) {
        fprintf(stderr, "fmu_describe: %s is incomplete\n", argv[1]);
        remove(argv[1]);
        return 1;
    }
    return 0;
}
