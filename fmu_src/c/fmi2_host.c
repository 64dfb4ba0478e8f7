/* fmi2_host: a small, independent FMI 2.0 co-simulation host (C99, libc + libdl).
 *
 * It proves that an FMU runs outside Python: it loads the FMU's shared library with
 * dlopen, instantiates it, sets start values, steps it on a fixed grid, records real
 * outputs to a CSV file and frees it again, optionally N times in one process.
 * The value references come from the command line (parafmu.fmu_src.chost builds it
 * from the model description), so the host parses no XML.
 *
 *   fmi2_host UNZIPPED_FMU_DIR --model-identifier ID --guid GUID [--start T0]
 *             --stop T1 --step H [--set NAME=VR:TYPE:VALUE ...] [--output VR ...]
 *             [--csv FILE] [--log] [--repeat N] [--quiet] [--dlclose]
 *
 *   TYPE is r (fmi2SetReal), i (fmi2SetInteger) or b (fmi2SetBoolean: 1|0|true|false).
 *   --set and --output may be repeated, or followed by several items.
 *
 * Sequence of one run: fmi2Instantiate (resources at file://DIR/resources) ->
 * fmi2SetupExperiment -> fmi2EnterInitializationMode -> the --set values ->
 * fmi2ExitInitializationMode -> fmi2DoStep(t0 + k*h, h) for k = 0 .. n-1 with
 * n = round((t1 - t0)/h), one fmi2GetReal of the --output references at t0 and after
 * every step -> fmi2Terminate -> fmi2FreeInstance. The CSV (header "time,<vr>,...",
 * "%.17g") is written by the last run only.
 *
 * Exit status: 0 all calls returned fmi2OK or fmi2Warning; 1 a call returned
 * fmi2Discard (stepping stops; the instance is still terminated and freed); 2 a call
 * returned fmi2Error (then only fmi2FreeInstance is called) or fmi2Fatal (then no FMU
 * function is called at all, as the standard requires: the host only frees its own
 * memory); 3 loading failed or fmi2Instantiate returned NULL; 4 bad command line or
 * the CSV file cannot be written.
 *
 * Last line on stdout (unless --quiet):
 *   steps=<n> wall_s=<s> realtime_factor=<simulated s / wall s>
 * summed over all runs; the wall time covers the FMU's calls in the stepping loops
 * (fmi2DoStep and fmi2GetReal, CLOCK_MONOTONIC), not the writing of the CSV.
 * --quiet also drops the FMU's log messages of status fmi2OK (the logger prints
 * "[instance] status category: message" to stderr); --log sets loggingOn.
 *
 * The library stays loaded until the process exits; --dlclose calls dlclose at the very
 * end (to check that the FMU survives being unloaded).
 */
#define _XOPEN_SOURCE 700 /* POSIX.1-2008 with XSI: realpath, clock_gettime, dlopen */

#include <ctype.h>
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2.h"

#define EXIT_DISCARD 1
#define EXIT_ERROR 2
#define EXIT_LOAD 3
#define EXIT_USAGE 4

/* ---- the functions the host looks up --------------------------------------------- */

typedef const char *(*fmi2GetTypesPlatformFn)(void);
typedef const char *(*fmi2GetVersionFn)(void);
typedef fmi2Component (*fmi2InstantiateFn)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                           const fmi2CallbackFunctions *, fmi2Boolean,
                                           fmi2Boolean);
typedef void (*fmi2FreeInstanceFn)(fmi2Component);
typedef fmi2Status (*fmi2SetupExperimentFn)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                            fmi2Boolean, fmi2Real);
typedef fmi2Status (*fmi2EnterInitializationModeFn)(fmi2Component);
typedef fmi2Status (*fmi2ExitInitializationModeFn)(fmi2Component);
typedef fmi2Status (*fmi2TerminateFn)(fmi2Component);
typedef fmi2Status (*fmi2GetRealFn)(fmi2Component, const fmi2ValueReference[], size_t,
                                    fmi2Real[]);
typedef fmi2Status (*fmi2SetRealFn)(fmi2Component, const fmi2ValueReference[], size_t,
                                    const fmi2Real[]);
typedef fmi2Status (*fmi2SetIntegerFn)(fmi2Component, const fmi2ValueReference[], size_t,
                                       const fmi2Integer[]);
typedef fmi2Status (*fmi2SetBooleanFn)(fmi2Component, const fmi2ValueReference[], size_t,
                                       const fmi2Boolean[]);
typedef fmi2Status (*fmi2DoStepFn)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

/* The typedefs must match fmi2.h's prototypes: a mismatch is a compiler diagnostic
 * ("comparison of distinct pointer types"). sizeof does not evaluate its operand, so
 * no symbol of the FMU is referenced by the host itself. */
#define SAME_TYPE(T, f) ((void)sizeof((T)0 == &(f)))

typedef struct {
    fmi2GetTypesPlatformFn GetTypesPlatform;
    fmi2GetVersionFn GetVersion;
    fmi2InstantiateFn Instantiate;
    fmi2FreeInstanceFn FreeInstance;
    fmi2SetupExperimentFn SetupExperiment;
    fmi2EnterInitializationModeFn EnterInitializationMode;
    fmi2ExitInitializationModeFn ExitInitializationMode;
    fmi2TerminateFn Terminate;
    fmi2GetRealFn GetReal;
    fmi2SetRealFn SetReal;
    fmi2SetIntegerFn SetInteger;
    fmi2SetBooleanFn SetBoolean;
    fmi2DoStepFn DoStep;
} Api;

static void check_types(void)
{
    SAME_TYPE(fmi2GetTypesPlatformFn, fmi2GetTypesPlatform);
    SAME_TYPE(fmi2GetVersionFn, fmi2GetVersion);
    SAME_TYPE(fmi2InstantiateFn, fmi2Instantiate);
    SAME_TYPE(fmi2FreeInstanceFn, fmi2FreeInstance);
    SAME_TYPE(fmi2SetupExperimentFn, fmi2SetupExperiment);
    SAME_TYPE(fmi2EnterInitializationModeFn, fmi2EnterInitializationMode);
    SAME_TYPE(fmi2ExitInitializationModeFn, fmi2ExitInitializationMode);
    SAME_TYPE(fmi2TerminateFn, fmi2Terminate);
    SAME_TYPE(fmi2GetRealFn, fmi2GetReal);
    SAME_TYPE(fmi2SetRealFn, fmi2SetReal);
    SAME_TYPE(fmi2SetIntegerFn, fmi2SetInteger);
    SAME_TYPE(fmi2SetBooleanFn, fmi2SetBoolean);
    SAME_TYPE(fmi2DoStepFn, fmi2DoStep);
}

/* dlsym returns an object pointer; copy its bits into the function pointer (POSIX
 * guarantees they are the same size and representation). */
static int lookup(void *lib, const char *name, void *fn, size_t size)
{
    void *symbol;
    dlerror();
    symbol = dlsym(lib, name);
    if (symbol == NULL) {
        const char *why = dlerror();
        fprintf(stderr, "fmi2_host: %s not found in the FMU's library: %s\n", name,
                why ? why : "NULL symbol");
        return 0;
    }
    if (size != sizeof symbol) {
        fprintf(stderr, "fmi2_host: function pointers differ in size from void *\n");
        return 0;
    }
    memcpy(fn, &symbol, size);
    return 1;
}

#define LOOKUP(lib, api, member) \
    lookup((lib), "fmi2" #member, &(api)->member, sizeof (api)->member)

static int load_api(void *lib, Api *api)
{
    int ok = 1;
    ok &= LOOKUP(lib, api, GetTypesPlatform);
    ok &= LOOKUP(lib, api, GetVersion);
    ok &= LOOKUP(lib, api, Instantiate);
    ok &= LOOKUP(lib, api, FreeInstance);
    ok &= LOOKUP(lib, api, SetupExperiment);
    ok &= LOOKUP(lib, api, EnterInitializationMode);
    ok &= LOOKUP(lib, api, ExitInitializationMode);
    ok &= LOOKUP(lib, api, Terminate);
    ok &= LOOKUP(lib, api, GetReal);
    ok &= LOOKUP(lib, api, SetReal);
    ok &= LOOKUP(lib, api, SetInteger);
    ok &= LOOKUP(lib, api, SetBoolean);
    ok &= LOOKUP(lib, api, DoStep);
    return ok;
}

/* ---- callbacks ------------------------------------------------------------------- */

static int g_quiet = 0;

static const char *status_name(fmi2Status status)
{
    switch (status) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "fmi2Status(?)";
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    char stack[1024];
    char *text = stack;
    int needed;
    va_list args;
    (void)env;
    if (g_quiet && status == fmi2OK)
        return;
    if (message == NULL)
        message = "";
    va_start(args, message);
    needed = vsnprintf(stack, sizeof stack, message, args);
    va_end(args);
    if (needed >= (int)sizeof stack) {
        char *heap = malloc((size_t)needed + 1);
        if (heap != NULL) {
            va_start(args, message);
            vsnprintf(heap, (size_t)needed + 1, message, args);
            va_end(args);
            text = heap;
        }
    } else if (needed < 0) {
        text = (char *)message; /* not a valid format: show it as it is */
    }
    fprintf(stderr, "[%s] %s %s: %s\n", instance ? instance : "?", status_name(status),
            category ? category : "", text);
    fflush(stderr);
    if (text != stack && text != message)
        free(text);
}

static void *allocate_memory(size_t n, size_t size)
{
    return calloc(n, size);
}

static void free_memory(void *p)
{
    free(p);
}

/* ---- command line ---------------------------------------------------------------- */

typedef struct {
    const char *name;
    fmi2ValueReference vr;
    char type; /* 'r', 'i', 'b' */
    fmi2Real real;
    fmi2Integer integer;
    fmi2Boolean boolean;
} StartValue;

typedef struct {
    const char *dir;
    const char *model_identifier;
    const char *guid;
    double start, stop, step;
    int have_stop, have_step;
    StartValue *sets;
    size_t n_sets;
    fmi2ValueReference *outputs;
    size_t n_outputs;
    const char *csv;
    int log;
    long repeat;
    int quiet;
    int do_dlclose;
} Options;

static void usage(FILE *to)
{
    fprintf(to,
            "usage: fmi2_host UNZIPPED_FMU_DIR --model-identifier ID --guid GUID\n"
            "                 [--start T0] --stop T1 --step H\n"
            "                 [--set NAME=VR:TYPE:VALUE ...] (TYPE r|i|b)\n"
            "                 [--output VR ...] [--csv FILE] [--log] [--repeat N]\n"
            "                 [--quiet] [--dlclose]\n");
}

static int parse_double(const char *text, double *value)
{
    char *end;
    errno = 0;
    *value = strtod(text, &end);
    return end != text && *end == '\0' && errno != ERANGE;
}

static int parse_long(const char *text, long *value)
{
    char *end;
    errno = 0;
    *value = strtol(text, &end, 10);
    return end != text && *end == '\0' && errno != ERANGE;
}

static int parse_vr(const char *text, fmi2ValueReference *vr)
{
    char *end;
    unsigned long value;
    if (!isdigit((unsigned char)text[0]))
        return 0;
    errno = 0;
    value = strtoul(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE || value > UINT_MAX)
        return 0;
    *vr = (fmi2ValueReference)value;
    return 1;
}

/* NAME=VR:TYPE:VALUE; NAME may itself contain '=' or ':', so split at the last '='. */
static int parse_set(char *text, StartValue *sv)
{
    char *eq = strrchr(text, '=');
    char *vr_text, *type_text, *value_text, *colon;
    long integer;
    if (eq == NULL)
        return 0;
    *eq = '\0';
    sv->name = text;
    vr_text = eq + 1;
    colon = strchr(vr_text, ':');
    if (colon == NULL)
        return 0;
    *colon = '\0';
    type_text = colon + 1;
    colon = strchr(type_text, ':');
    if (colon == NULL)
        return 0;
    *colon = '\0';
    value_text = colon + 1;
    if (!parse_vr(vr_text, &sv->vr) || strlen(type_text) != 1)
        return 0;
    sv->type = type_text[0];
    switch (sv->type) {
    case 'r':
        return parse_double(value_text, &sv->real);
    case 'i':
        if (!parse_long(value_text, &integer) || integer < INT_MIN || integer > INT_MAX)
            return 0;
        sv->integer = (fmi2Integer)integer;
        return 1;
    case 'b':
        if (strcmp(value_text, "1") == 0 || strcmp(value_text, "true") == 0)
            sv->boolean = fmi2True;
        else if (strcmp(value_text, "0") == 0 || strcmp(value_text, "false") == 0)
            sv->boolean = fmi2False;
        else
            return 0;
        return 1;
    }
    return 0;
}

static int parse_options(int argc, char **argv, Options *o)
{
    int i;
    enum { NONE, SETS, OUTPUTS } list = NONE;
    memset(o, 0, sizeof *o);
    o->repeat = 1;
    o->sets = calloc((size_t)argc, sizeof *o->sets);
    o->outputs = calloc((size_t)argc, sizeof *o->outputs);
    if (o->sets == NULL || o->outputs == NULL) {
        fprintf(stderr, "fmi2_host: out of memory\n");
        return 0;
    }
    for (i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        const char *value = (i + 1 < argc) ? argv[i + 1] : NULL;
        if (strncmp(arg, "--", 2) != 0) {
            if (list == SETS) {
                if (!parse_set(argv[i], &o->sets[o->n_sets++])) {
                    fprintf(stderr, "fmi2_host: --set %s: expected NAME=VR:TYPE:VALUE with "
                            "TYPE r|i|b\n", arg);
                    return 0;
                }
            } else if (list == OUTPUTS) {
                if (!parse_vr(arg, &o->outputs[o->n_outputs++])) {
                    fprintf(stderr, "fmi2_host: --output %s: expected a value reference\n",
                            arg);
                    return 0;
                }
            } else if (o->dir == NULL) {
                o->dir = arg;
            } else {
                fprintf(stderr, "fmi2_host: unexpected argument %s\n", arg);
                return 0;
            }
            continue;
        }
        list = NONE;
        if (strcmp(arg, "--help") == 0) {
            usage(stdout);
            exit(0);
        } else if (strcmp(arg, "--log") == 0) {
            o->log = 1;
        } else if (strcmp(arg, "--quiet") == 0) {
            o->quiet = 1;
        } else if (strcmp(arg, "--dlclose") == 0) {
            o->do_dlclose = 1;
        } else if (strcmp(arg, "--set") == 0) {
            list = SETS;
        } else if (strcmp(arg, "--output") == 0) {
            list = OUTPUTS;
        } else if (value == NULL) {
            fprintf(stderr, "fmi2_host: %s needs a value\n", arg);
            return 0;
        } else {
            int ok = 1;
            ++i;
            if (strcmp(arg, "--model-identifier") == 0) {
                o->model_identifier = value;
            } else if (strcmp(arg, "--guid") == 0) {
                o->guid = value;
            } else if (strcmp(arg, "--start") == 0) {
                ok = parse_double(value, &o->start);
            } else if (strcmp(arg, "--stop") == 0) {
                ok = o->have_stop = parse_double(value, &o->stop);
            } else if (strcmp(arg, "--step") == 0) {
                ok = o->have_step = parse_double(value, &o->step);
            } else if (strcmp(arg, "--csv") == 0) {
                o->csv = value;
            } else if (strcmp(arg, "--repeat") == 0) {
                ok = parse_long(value, &o->repeat) && o->repeat >= 1;
            } else {
                fprintf(stderr, "fmi2_host: unknown option %s\n", arg);
                return 0;
            }
            if (!ok) {
                fprintf(stderr, "fmi2_host: %s %s: not a valid value\n", arg, value);
                return 0;
            }
        }
    }
    if (o->dir == NULL || o->model_identifier == NULL || o->guid == NULL || !o->have_stop
        || !o->have_step) {
        fprintf(stderr, "fmi2_host: UNZIPPED_FMU_DIR, --model-identifier, --guid, --stop "
                "and --step are required\n");
        return 0;
    }
    if (!(isfinite(o->start) && isfinite(o->stop) && isfinite(o->step) && o->step > 0.0
          && o->stop >= o->start)) {
        fprintf(stderr, "fmi2_host: need finite times with --step > 0 and --stop >= "
                "--start\n");
        return 0;
    }
    if ((o->stop - o->start) / o->step > 1e15) {
        fprintf(stderr, "fmi2_host: too many steps\n");
        return 0;
    }
    return 1;
}

/* ---- paths ----------------------------------------------------------------------- */

static char *join(const char *a, const char *b, const char *c, const char *d)
{
    size_t n = strlen(a) + strlen(b) + strlen(c) + strlen(d) + 1;
    char *s = malloc(n);
    if (s != NULL)
        snprintf(s, n, "%s%s%s%s", a, b, c, d);
    return s;
}

/* file:// URI of an absolute path, percent-encoded as Python's pathlib.Path.as_uri()
 * (and so fmpy) does: unreserved characters and '/' stay. */
static char *file_uri(const char *path)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t n = strlen(path);
    char *uri = malloc(7 + 3 * n + 1);
    char *out;
    const unsigned char *p;
    if (uri == NULL)
        return NULL;
    memcpy(uri, "file://", 7);
    out = uri + 7;
    for (p = (const unsigned char *)path; *p; ++p) {
        if (isalnum(*p) || strchr("/-._~", *p) != NULL) {
            *out++ = (char)*p;
        } else {
            *out++ = '%';
            *out++ = hex[*p >> 4];
            *out++ = hex[*p & 15];
        }
    }
    *out = '\0';
    return uri;
}

/* ---- one run --------------------------------------------------------------------- */

typedef struct {
    long steps;
    double wall_s;
    double simulated_s;
} Totals;

enum { PHASE_INSTANTIATED, PHASE_INITIALIZING, PHASE_STEPPING };

/* The outcome of a call: returns 1 to carry on, 0 to stop. */
static int check(fmi2Status status, const char *call, double t, int *rc, int *fatal)
{
    switch (status) {
    case fmi2OK:
    case fmi2Warning:
        return 1;
    case fmi2Discard:
        fprintf(stderr, "fmi2_host: %s returned fmi2Discard at t=%.17g\n", call, t);
        if (*rc < EXIT_DISCARD)
            *rc = EXIT_DISCARD;
        return 0;
    case fmi2Fatal:
        *fatal = 1;
        /* fall through */
    default:
        fprintf(stderr, "fmi2_host: %s returned %s at t=%.17g\n", call, status_name(status),
                t);
        *rc = EXIT_ERROR;
        return 0;
    }
}

static double monotonic_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void write_row(FILE *csv, double t, const fmi2Real *values, size_t n)
{
    size_t j;
    fprintf(csv, "%.17g", t);
    for (j = 0; j < n; ++j)
        fprintf(csv, ",%.17g", values[j]);
    fputc('\n', csv);
}

static int run_once(const Api *api, const Options *o, const char *resources,
                    const fmi2CallbackFunctions *callbacks, FILE *csv, fmi2Real *values,
                    Totals *totals)
{
    int rc = 0, fatal = 0, phase = PHASE_INSTANTIATED;
    /* round((t1 - t0)/h) for a non-negative quotient, without libm */
    long n_steps = (long)((o->stop - o->start) / o->step + 0.5), k;
    double t = o->start, wall0 = 0.0;
    size_t j;
    fmi2Component c;

    c = api->Instantiate(o->model_identifier, fmi2CoSimulation, o->guid, resources,
                         callbacks, fmi2False, o->log ? fmi2True : fmi2False);
    if (c == NULL) {
        fprintf(stderr, "fmi2_host: fmi2Instantiate returned NULL\n");
        return EXIT_LOAD;
    }
    if (!check(api->SetupExperiment(c, fmi2False, 0.0, o->start, fmi2False, o->stop),
               "fmi2SetupExperiment", t, &rc, &fatal))
        goto end;
    if (!check(api->EnterInitializationMode(c), "fmi2EnterInitializationMode", t, &rc,
               &fatal))
        goto end;
    phase = PHASE_INITIALIZING;
    for (j = 0; j < o->n_sets; ++j) {
        const StartValue *sv = &o->sets[j];
        fmi2Status status;
        const char *call;
        if (sv->type == 'r') {
            status = api->SetReal(c, &sv->vr, 1, &sv->real);
            call = "fmi2SetReal";
        } else if (sv->type == 'i') {
            status = api->SetInteger(c, &sv->vr, 1, &sv->integer);
            call = "fmi2SetInteger";
        } else {
            status = api->SetBoolean(c, &sv->vr, 1, &sv->boolean);
            call = "fmi2SetBoolean";
        }
        if (status != fmi2OK && status != fmi2Warning)
            fprintf(stderr, "fmi2_host: setting %s (value reference %u)\n", sv->name, sv->vr);
        if (!check(status, call, t, &rc, &fatal))
            goto end;
    }
    if (!check(api->ExitInitializationMode(c), "fmi2ExitInitializationMode", t, &rc,
               &fatal))
        goto end;
    phase = PHASE_STEPPING;
    if (o->n_outputs > 0
        && !check(api->GetReal(c, o->outputs, o->n_outputs, values), "fmi2GetReal", t, &rc,
                  &fatal))
        goto end;
    if (csv != NULL)
        write_row(csv, t, values, o->n_outputs);

    for (k = 0; k < n_steps; ++k) {
        fmi2Status got = fmi2OK;
        t = o->start + (double)k * o->step;
        /* timed: the FMU's calls of the step, not the host's CSV writing */
        wall0 = monotonic_s();
        fmi2Status stepped = api->DoStep(c, t, o->step, fmi2True);
        if (stepped <= fmi2Warning && o->n_outputs > 0)
            got = api->GetReal(c, o->outputs, o->n_outputs, values);
        totals->wall_s += monotonic_s() - wall0;
        if (!check(stepped, "fmi2DoStep", t, &rc, &fatal))
            break;
        t = o->start + (double)(k + 1) * o->step;
        totals->steps += 1;
        totals->simulated_s += o->step;
        if (o->n_outputs > 0 && !check(got, "fmi2GetReal", t, &rc, &fatal))
            break;
        if (csv != NULL)
            write_row(csv, t, values, o->n_outputs);
    }

end:
    if (fatal)
        return rc; /* fmi2Fatal: no FMU function may be called any more */
    if (rc < EXIT_ERROR && phase == PHASE_STEPPING)
        check(api->Terminate(c), "fmi2Terminate", t, &rc, &fatal);
    if (!fatal)
        api->FreeInstance(c);
    return rc;
}

/* ---- main ------------------------------------------------------------------------ */

int main(int argc, char **argv)
{
    Options o;
    Api api;
    void *lib;
    char *dir, *library, *resources_path, *resources;
    fmi2Real *values;
    const char *version;
    long run;
    int rc = 0;
    Totals totals = {0, 0.0, 0.0};
    fmi2CallbackFunctions callbacks = {logger, allocate_memory, free_memory, NULL, NULL};

    check_types();
    if (!parse_options(argc, argv, &o)) {
        usage(stderr);
        return EXIT_USAGE;
    }
    g_quiet = o.quiet;

    dir = realpath(o.dir, NULL);
    if (dir == NULL) {
        fprintf(stderr, "fmi2_host: %s: %s\n", o.dir, strerror(errno));
        return EXIT_LOAD;
    }
    library = join(dir, "/binaries/linux64/", o.model_identifier, ".so");
    resources_path = join(dir, "/resources", "", "");
    resources = resources_path ? file_uri(resources_path) : NULL;
    values = calloc(o.n_outputs + 1, sizeof *values);
    if (library == NULL || resources == NULL || values == NULL) {
        fprintf(stderr, "fmi2_host: out of memory\n");
        return EXIT_LOAD;
    }

    lib = dlopen(library, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        const char *why = dlerror();
        fprintf(stderr, "fmi2_host: cannot load %s: %s\n", library, why ? why : "?");
        return EXIT_LOAD;
    }
    if (!load_api(lib, &api))
        return EXIT_LOAD;
    version = api.GetVersion();
    if (version == NULL || strcmp(version, fmi2Version) != 0)
        fprintf(stderr, "fmi2_host: warning: fmi2GetVersion returned \"%s\", not \"%s\"\n",
                version ? version : "(null)", fmi2Version);
    version = api.GetTypesPlatform();
    if (version == NULL || strcmp(version, fmi2TypesPlatform) != 0)
        fprintf(stderr, "fmi2_host: warning: fmi2GetTypesPlatform returned \"%s\", not "
                "\"%s\"\n", version ? version : "(null)", fmi2TypesPlatform);

    for (run = 1; run <= o.repeat && rc == 0; ++run) {
        FILE *csv = NULL;
        if (run == o.repeat && o.csv != NULL) {
            size_t j;
            csv = fopen(o.csv, "w");
            if (csv == NULL) {
                fprintf(stderr, "fmi2_host: cannot write %s: %s\n", o.csv, strerror(errno));
                rc = EXIT_USAGE;
                break;
            }
            fputs("time", csv);
            for (j = 0; j < o.n_outputs; ++j)
                fprintf(csv, ",%u", o.outputs[j]);
            fputc('\n', csv);
        }
        rc = run_once(&api, &o, resources, &callbacks, csv, values, &totals);
        if (csv != NULL && fclose(csv) != 0) {
            fprintf(stderr, "fmi2_host: writing %s: %s\n", o.csv, strerror(errno));
            if (rc == 0)
                rc = EXIT_USAGE;
        }
        if (rc != 0 && o.repeat > 1)
            fprintf(stderr, "fmi2_host: run %ld of %ld failed\n", run, o.repeat);
    }

    if (!o.quiet) {
        double factor = totals.wall_s > 0.0 ? totals.simulated_s / totals.wall_s : INFINITY;
        printf("steps=%ld wall_s=%.9g realtime_factor=%.9g\n", totals.steps, totals.wall_s,
               factor);
        fflush(stdout);
    }
    if (o.do_dlclose && dlclose(lib) != 0) {
        const char *why = dlerror();
        fprintf(stderr, "fmi2_host: dlclose: %s\n", why ? why : "?");
    }
    free(values);
    free(resources);
    free(resources_path);
    free(library);
    free(dir);
    free(o.sets);
    free(o.outputs);
    return rc;
}
