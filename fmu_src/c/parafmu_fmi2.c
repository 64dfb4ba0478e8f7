/* parafmu's FMI 2.0 co-simulation binary: the FMI state machine in C over a slave
 * written in Python (fmu_src/fmi2.py and the slave classes).
 *
 * Why our own binary: pythonfmu 0.7's export layer turns every Python exception into
 * fmi2Fatal after releasing the instance's references (released again on free),
 * finalizes the interpreter when the library unloads, and has no link to libpython
 * (a C host cannot load it). This layer
 *
 *  - finds Python itself: the host's own when it is a Python process (symbols found
 *    with dlsym(RTLD_DEFAULT)), else the libpython the FMU was built with, recorded at
 *    build time in resources/parafmu_fmu/python.txt, loaded with RTLD_GLOBAL; every
 *    Python C-API function is called through a pointer resolved here, and only
 *    functions of Python's stable ABI are used, so one binary serves Python >= 3.10;
 *  - never finalizes an interpreter (finalizing Python with compiled numba kernels
 *    in the process crashed C hosts at exit);
 *  - keeps the FMI 2.0 state machine here, with one table of the states in which each
 *    call is allowed (MASK_* below, the standard's table of section 4.2.4); a call
 *    outside them returns fmi2Error, "illegal call sequence", and puts the instance in
 *    its error state; a step past the stop time is refused the same way (2.1.6);
 *  - keeps every variable's value in buffers shared with Python (numpy arrays the
 *    slave owns), so fmi2Get/Set never enter Python; a set is checked against the
 *    variable's causality and variability;
 *  - steps through a compiled step function (a numba cfunc whose address the slave
 *    hands over) without entering Python at all, or else calls the slave's do_step;
 *  - turns any Python exception into fmi2Error with its text logged: the instance can
 *    then be reset or freed; fmi2Fatal is never returned;
 *  - passes every message of status discard, error or fatal to the logger whatever
 *    the logging settings, and the others when logging is on for their category.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2.h"

/* glibc symbol versions. Built against glibc >= 2.34, dlopen, dlsym and dlerror bind to
 * their GLIBC_2.34 versions (libdl merged into libc), and the binary would not load on
 * an older glibc. The same functions keep their original versions in every glibc, the
 * architecture's baseline, so the binary binds to those: on an older glibc they are
 * found in libdl.so.2, which the build names as a needed library (packaging.py). The
 * build reads the versions the binary needs and prints the oldest glibc it loads on
 * (GLIBC_2.2.5 on x86-64: every glibc; tests/test_fmu_binary.py holds it to that).
 * memcpy binds to its first version (memmove's code); glibc 2.38 turns strtol into
 * __isoc23_strtol@GLIBC_2.38 under _GNU_SOURCE, bound back to strtol here (the two
 * differ only in bases 0 and 2, where C23 reads a "0b" prefix; this binary reads base
 * 16, the URI's percent-encoded bytes). */
#if defined(__GLIBC__) && defined(__x86_64__) && !defined(__ILP32__)
#define PARAFMU_GLIBC_BASELINE "GLIBC_2.2.5"
__asm__(".symver memcpy,memcpy@" PARAFMU_GLIBC_BASELINE);
#elif defined(__GLIBC__) && defined(__aarch64__)
#define PARAFMU_GLIBC_BASELINE "GLIBC_2.17"
#endif
#ifdef PARAFMU_GLIBC_BASELINE
__asm__(".symver dlopen,dlopen@" PARAFMU_GLIBC_BASELINE);
__asm__(".symver dlsym,dlsym@" PARAFMU_GLIBC_BASELINE);
__asm__(".symver dlerror,dlerror@" PARAFMU_GLIBC_BASELINE);
#if __GLIBC_PREREQ(2, 38)
__asm__(".symver __isoc23_strtol,strtol@" PARAFMU_GLIBC_BASELINE);
#endif
#endif

#ifndef PARAFMU_MODEL_IDENTIFIER
#define PARAFMU_MODEL_IDENTIFIER "unknown"
#endif

/* ------------------------------------------------------------------------------ */
/* The Python C API, resolved at run time (stable ABI functions only)            */
/* ------------------------------------------------------------------------------ */

typedef struct _object PyObject;
typedef int PyGILState_STATE;
typedef ssize_t Py_ssize_t;
#define PY_FILE_INPUT 257

#define PY_FUNCTIONS(X) \
    X(int, Py_IsInitialized, (void)) \
    X(void, Py_InitializeEx, (int)) \
    X(void *, PyEval_SaveThread, (void)) \
    X(PyGILState_STATE, PyGILState_Ensure, (void)) \
    X(void, PyGILState_Release, (PyGILState_STATE)) \
    X(void, Py_IncRef, (PyObject *)) \
    X(void, Py_DecRef, (PyObject *)) \
    X(PyObject *, PyErr_Occurred, (void)) \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **)) \
    X(void, PyErr_Clear, (void)) \
    X(PyObject *, PyObject_Str, (PyObject *)) \
    X(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, Py_ssize_t *)) \
    X(PyObject *, PyUnicode_FromString, (const char *)) \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *)) \
    X(PyObject *, PyObject_CallMethod, (PyObject *, const char *, const char *, ...)) \
    X(long long, PyLong_AsLongLong, (PyObject *)) \
    X(PyObject *, PySequence_GetItem, (PyObject *, Py_ssize_t)) \
    X(Py_ssize_t, PySequence_Size, (PyObject *)) \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t)) \
    X(int, PyBytes_AsStringAndSize, (PyObject *, char **, Py_ssize_t *)) \
    X(PyObject *, Py_CompileString, (const char *, const char *, int)) \
    X(PyObject *, PyEval_EvalCode, (PyObject *, PyObject *, PyObject *)) \
    X(PyObject *, PyDict_New, (void)) \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *)) \
    X(PyObject *, PyDict_GetItemString, (PyObject *, const char *)) \
    X(PyObject *, PyImport_ImportModule, (const char *)) \
    X(wchar_t *, Py_DecodeLocale, (const char *, size_t *)) \
    X(void, Py_SetPythonHome, (const wchar_t *))

#define DECLARE(ret, name, args) static ret(*p_##name) args;
PY_FUNCTIONS(DECLARE)
#undef DECLARE

static int python_ready = 0;           /* the pointers are resolved, Python runs */
static int python_started_here = 0;    /* this binary started the interpreter */
static PyObject *bootstrap_load = NULL; /* the bootstrap's load(resources, ...) */
static char python_problem[2048] = ""; /* why Python could not be set up */

/* The bootstrap, run once per process (its `load` kept in sys.modules under a name
 * from a hash of its text, so a binary loaded and unloaded a thousand times — fmpy
 * unloads it at every fmi2FreeInstance — compiles it once and holds nothing more per
 * load; another text, from another build, gets its own name): loads the FMU's Python package
 * resources/parafmu_fmu under a name derived from its content (so two FMUs, or a host
 * module of the same name, never collide; re-instantiating re-executes nothing) and
 * adds the build Python's site folders when this binary started the interpreter. */
static const char *BOOTSTRAP =
    "def load(resources, embedded):\n"
    "    import hashlib, importlib, importlib.util, os, sys\n"
    "    folder = os.path.join(resources, 'parafmu_fmu')\n"
    "    gone = []\n"
    "    if embedded:\n"
    "        import site\n"
    "        with open(os.path.join(folder, 'python.txt'), encoding='utf-8') as f:\n"
    "            lines = f.read().splitlines()\n"
    "        gone = [entry for entry in lines[2:] if entry and not os.path.isdir(entry)]\n"
    "        for entry in lines[2:]:\n"
    "            if entry and entry not in sys.path and entry not in gone:\n"
    "                site.addsitedir(entry)\n"
    "    digest = hashlib.sha256()\n"
    "    for name in sorted(os.listdir(folder)):\n"
    "        if name.endswith(('.py', '.json', '.txt')):\n"
    "            with open(os.path.join(folder, name), 'rb') as f:\n"
    "                digest.update(name.encode() + b'\\0' + f.read())\n"
    "    name = '_parafmu_fmu_' + digest.hexdigest()[:16]\n"
    "    for needed in ('numpy',):\n"
    "        if importlib.util.find_spec(needed) is None:\n"
    "            raise ImportError(f'the FMU runs in Python and needs {needed} there: the '\n"
    "                              f'Python {sys.version.split()[0]} at {sys.prefix} has no '\n"
    "                              f'{needed} (install numpy, scipy and numba in it)'\n"
    "                              + (f'; the site folder the FMU was built with, '\n"
    "                                 f'{\", \".join(gone)}, is gone (a moved or removed '\n"
    "                                 f'environment: restore it, or rebuild the FMU)'\n"
    "                                 if gone else ''))\n"
    "    if name not in sys.modules:\n"
    "        spec = importlib.util.spec_from_file_location(\n"
    "            name, os.path.join(folder, '__init__.py'),\n"
    "            submodule_search_locations=[folder])\n"
    "        module = importlib.util.module_from_spec(spec)\n"
    "        sys.modules[name] = module\n"
    "        try:\n"
    "            spec.loader.exec_module(module)\n"
    "        except BaseException:\n"
    "            del sys.modules[name]\n"
    "            raise\n"
    "    runtime = importlib.import_module(name + '.fmi2')\n"
    "    runtime.GONE_SITE_FOLDERS = tuple(gone)\n"
    "    return runtime\n"
    "import sys as _sys, types as _types\n"
    "_kept = _sys.modules.get(_KEEP_AS)\n"
    "if _kept is None:\n"
    "    _kept = _types.ModuleType(_KEEP_AS, 'the parafmu FMU binary bootstrap')\n"
    "    _kept.load = load\n"
    "    _sys.modules[_KEEP_AS] = _kept\n"
    "load = _kept.load\n";

/* sys.modules' name of this bootstrap text: "_parafmu_bootstrap_" + FNV-1a of it. */
static void bootstrap_name(char *out, size_t size) {
    uint64_t hash = 1469598103934665603ULL;
    for (const unsigned char *c = (const unsigned char *)BOOTSTRAP; *c; c++)
        hash = (hash ^ *c) * 1099511628211ULL;
    snprintf(out, size, "_parafmu_bootstrap_%016llx", (unsigned long long)hash);
}

/* The kept bootstrap's load (a new reference), or NULL when this process has none. */
static PyObject *kept_bootstrap(const char *name) {
    PyObject *sys = p_PyImport_ImportModule("sys");
    PyObject *modules = sys ? p_PyObject_GetAttrString(sys, "modules") : NULL;
    PyObject *kept = modules ? p_PyDict_GetItemString(modules, name) : NULL; /* borrowed */
    PyObject *load = kept ? p_PyObject_GetAttrString(kept, "load") : NULL;
    if (!load) p_PyErr_Clear();
    if (modules) p_Py_DecRef(modules);
    if (sys) p_Py_DecRef(sys);
    return load;
}

static int resolve_python(void *handle) {
#define RESOLVE(ret, name, args) \
    p_##name = (ret(*) args)dlsym(handle, #name); \
    if (!p_##name) { \
        snprintf(python_problem, sizeof python_problem, \
                 "the Python library lacks %s (Python >= 3.10 is needed)", #name); \
        return 0; \
    }
    PY_FUNCTIONS(RESOLVE)
#undef RESOLVE
    return 1;
}

/* Line `line` (0: the build Python's libpython, 1: its home, sys.base_prefix) of
 * resources/parafmu_fmu/python.txt. */
static int recorded_python(const char *resources, int line, char *out, size_t size) {
    char path[4096];
    snprintf(path, sizeof path, "%s/parafmu_fmu/python.txt", resources);
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(python_problem, sizeof python_problem, "cannot read %s", path);
        return 0;
    }
    int ok = 1;
    for (int k = 0; ok && k <= line; k++) ok = fgets(out, (int)size, f) != NULL;
    fclose(f);
    if (!ok) {
        snprintf(python_problem, sizeof python_problem, "%s is empty", path);
        return 0;
    }
    out[strcspn(out, "\r\n")] = '\0';
    return 1;
}

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;

static int setup_python(const char *resources);

/* Make Python usable: the process's own interpreter, or the recorded libpython.
 * Returns 1 when ready; else python_problem says why. Set up once per process (and
 * binary), under a lock: hosts may instantiate from several threads. */
static int ensure_python(const char *resources) {
    pthread_mutex_lock(&python_lock);
    int ready = python_ready || setup_python(resources);
    pthread_mutex_unlock(&python_lock);
    return ready;
}

static int setup_python(const char *resources) {
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") && dlsym(RTLD_DEFAULT, "PyGILState_Ensure")) {
        if (!resolve_python(RTLD_DEFAULT)) return 0;
    } else {
        char library[4096];
        if (!recorded_python(resources, 0, library, sizeof library)) return 0;
        void *handle = dlopen(library, RTLD_NOW | RTLD_GLOBAL);
        if (!handle) {
            snprintf(python_problem, sizeof python_problem,
                     "the FMU runs in Python and needs the Python library it was built "
                     "with, %s: %s", library, dlerror());
            return 0;
        }
        if (!resolve_python(handle)) return 0;
    }
    if (!p_Py_IsInitialized()) {
        /* A C host: start the interpreter (no signal handlers: the host owns them)
         * and release the GIL; it is never finalized. */
        char home[4096];
        if (!recorded_python(resources, 1, home, sizeof home)) return 0;
        /* the build Python's own standard library, not one found on PATH */
        static wchar_t *whome = NULL;
        if (!whome) whome = p_Py_DecodeLocale(home, NULL);
        if (whome) p_Py_SetPythonHome(whome);
        p_Py_InitializeEx(0);
        python_started_here = 1;
        p_PyEval_SaveThread();
    }
    PyGILState_STATE gil = p_PyGILState_Ensure();
    char name[64];
    bootstrap_name(name, sizeof name);
    bootstrap_load = kept_bootstrap(name);     /* loaded before in this process */
    if (!bootstrap_load) {
        PyObject *code = p_Py_CompileString(BOOTSTRAP, "<parafmu bootstrap>", PY_FILE_INPUT);
        PyObject *globals = code ? p_PyDict_New() : NULL;
        PyObject *builtins = globals ? p_PyImport_ImportModule("builtins") : NULL;
        PyObject *keep_as = builtins ? p_PyUnicode_FromString(name) : NULL;
        PyObject *result = NULL;
        if (keep_as && p_PyDict_SetItemString(globals, "__builtins__", builtins) == 0
                && p_PyDict_SetItemString(globals, "_KEEP_AS", keep_as) == 0)
            result = p_PyEval_EvalCode(code, globals, globals);
        if (result) {
            bootstrap_load = p_PyDict_GetItemString(globals, "load");
            if (bootstrap_load) p_Py_IncRef(bootstrap_load);
        }
        if (!bootstrap_load) {
            snprintf(python_problem, sizeof python_problem,
                     "the FMU's bootstrap did not compile");
            p_PyErr_Clear();
        }
        if (result) p_Py_DecRef(result);
        if (keep_as) p_Py_DecRef(keep_as);
        if (builtins) p_Py_DecRef(builtins);
        if (globals) p_Py_DecRef(globals);
        if (code) p_Py_DecRef(code);
    }
    p_PyGILState_Release(gil);
    python_ready = bootstrap_load != NULL;
    return python_ready;
}

/* ------------------------------------------------------------------------------ */
/* Instances and the state machine                                               */
/* ------------------------------------------------------------------------------ */

typedef enum {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    STEP_COMPLETE = 1 << 2,
    STEP_FAILED = 1 << 3, /* a step returned fmi2Discard (the model is left at its start) */
    TERMINATED = 1 << 4,
    ERROR_STATE = 1 << 5, /* a call returned fmi2Error */
} State;
/* Never entered: stepInProgress and stepCanceled (no asynchronous steps: fmi2DoStep
 * never returns fmi2Pending), fatal (fmi2Fatal is never returned). */

#define ANY_STATE (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR_STATE)
#define INITIALIZED (STEP_COMPLETE | STEP_FAILED | TERMINATED)

/* The states in which each call is allowed: the table "allowed function calls in the
 * respective states" of FMI 2.0.x section 4.2.4 (co-simulation), to the letter, its
 * numbered conditions (which variables may be set or got) applied per variable below.
 * fmi2GetTypesPlatform and fmi2GetVersion have no instance; fmi2Instantiate has none
 * yet; fmi2FreeInstance is allowed in every state we enter (all but stepInProgress).
 * stepFailed allows only what inspects the instance or leaves the state: the getters,
 * the status getters, every FMU-state call (fmi2SetFMUstate restores the state the
 * FMU state was taken in, as the standard's figure says: "transitions to the given
 * state"), fmi2Terminate, fmi2Reset, fmi2FreeInstance. No fmi2DoStep, no fmi2Set*. */
#define MASK_SetDebugLogging ANY_STATE
#define MASK_SetupExperiment INSTANTIATED
#define MASK_EnterInitializationMode INSTANTIATED
#define MASK_ExitInitializationMode INITIALIZATION_MODE
#define MASK_Terminate (STEP_COMPLETE | STEP_FAILED)
#define MASK_Reset ANY_STATE
#define MASK_Get (INITIALIZATION_MODE | INITIALIZED | ERROR_STATE)
#define MASK_Set (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE)
#define MASK_GetFMUstate ANY_STATE
#define MASK_SetFMUstate ANY_STATE
#define MASK_FreeFMUstate ANY_STATE
#define MASK_SerializeFMUstate ANY_STATE /* SerializedFMUstateSize, Serialize, DeSerialize */
#define MASK_GetDirectionalDerivative (INITIALIZATION_MODE | INITIALIZED | ERROR_STATE)
#define MASK_SetRealInputDerivatives (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives (INITIALIZED | ERROR_STATE)
#define MASK_DoStep STEP_COMPLETE
#define MASK_CancelStep 0 /* stepInProgress only: never entered */
#define MASK_GetStatus INITIALIZED /* fmi2Get{,Real,Integer,Boolean,String}Status */

/* How a variable may be set (its kind, from the slave's declarations): conditions 1, 3
 * and 6 of the table (section 4.2.4). */
enum { KIND_FIXED_PARAMETER, KIND_TUNABLE_PARAMETER, KIND_INPUT, KIND_NOT_SETTABLE };
static const int SET_MASK_OF_KIND[] = {
    INSTANTIATED | INITIALIZATION_MODE,                 /* fixed parameter */
    INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE, /* tunable parameter */
    INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE, /* input */
    0,                                                  /* output, calculated, local */
};
enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN };
static const char *TYPE_NAMES[] = {"Real", "Integer", "Boolean"};

/* Step function of the compiled model: (buffers, dimensions, t, h) -> code. */
typedef int32_t (*StepFunction)(double **, int64_t *, double, double);
#define MAX_STEP_BUFFERS 32

/* Python status codes (fmi2Status values) returned by the slave's calls. */
typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char *name;
    int state;
    int logging_on;
    unsigned categories;  /* bit per CATEGORIES entry */
    PyObject *slave;
    /* the value buffers (owned by the slave's numpy arrays) */
    double *reals;
    int32_t *integers;
    int32_t *booleans;
    int64_t counts[3];
    /* per value reference: type, index in its buffer, kind */
    int32_t *variables;
    int64_t n_variables;
    int dirty;  /* values set since the outputs were last calculated */
    int feedthrough; /* outputs depend directly on inputs: calculated in step mode too */
    int refused; /* the last step was refused: fmi2Terminated reports it */
    /* the compiled step */
    StepFunction step;
    double *step_buffers[MAX_STEP_BUFFERS];
    int64_t *step_dims;
    double *clock; /* current time, shared with the slave */
    double *stop;  /* stop time (+inf: none defined), shared with the slave */
} Instance;

/* The error state is entered when a call returns fmi2Error in instantiated,
 * initialization mode or slaveInitialized (the figure of section 4.2.4: the transition
 * leaves "slaveUnderEvaluation"); an error in terminated leaves the instance there. */
static void enter_error(Instance *inst) {
    if (inst->state != TERMINATED) inst->state = ERROR_STATE;
}

static const char *CATEGORIES[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                   "logStatusFatal", "logCalls", "logAll"};
#define N_CATEGORIES (sizeof CATEGORIES / sizeof *CATEGORIES)
#define CATEGORY_CALLS 4

static const char *category_of_status(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static int category_index(const char *name) {
    for (size_t k = 0; k < N_CATEGORIES; k++)
        if (strcmp(name, CATEGORIES[k]) == 0) return (int)k;
    return -1;
}

/* Errors and refused steps reach the logger always (they say why a run cannot go on
 * as asked); the rest with logging on for their category. */
static void emit(Instance *inst, fmi2Status status, const char *category, const char *text) {
    if (!inst->logger) return;
    int index = category_index(category);
    int enabled = inst->logging_on && (index < 0 || (inst->categories >> index) & 1u);
    if (!(status >= fmi2Discard || enabled)) return;
    /* the message is a format string to the host: its own '%' are doubled */
    char escaped[2048];
    size_t k = 0;
    for (const char *s = text; *s && k + 2 < sizeof escaped; s++) {
        if (*s == '%') escaped[k++] = '%';
        escaped[k++] = *s;
    }
    escaped[k] = '\0';
    inst->logger(inst->environment, inst->name, status, category, escaped);
}

static void logf_(Instance *inst, fmi2Status status, const char *format, ...) {
    char text[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    emit(inst, status, category_of_status(status), text);
}

static void log_call(Instance *inst, const char *call) {
    if (inst->logging_on && (inst->categories >> CATEGORY_CALLS) & 1u)
        emit(inst, fmi2OK, "logCalls", call);
}

/* An error: logged, and the instance enters its error state. */
static fmi2Status fail(Instance *inst, const char *format, ...) {
    char text[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    emit(inst, fmi2Error, "logStatusError", text);
    enter_error(inst);
    return fmi2Error;
}

static int allowed(Instance *inst, int mask, const char *call) {
    if (inst->state & mask) return 1;
    static const char *names[] = {"instantiated", "initialization mode", "step complete",
                                  "step failed", "terminated", "error"};
    const char *here = "unknown";
    for (int k = 0; k < 6; k++)
        if (inst->state == (1 << k)) here = names[k];
    fail(inst, "%s: illegal call sequence: not allowed in state '%s'", call, here);
    return 0;
}

#define BEGIN(call, mask) \
    Instance *inst = (Instance *)c; \
    if (!inst) return fmi2Error; \
    log_call(inst, call); \
    if (!allowed(inst, mask, call)) return fmi2Error;

/* ------------------------------------------------------------------------------ */
/* Calls into the slave                                                          */
/* ------------------------------------------------------------------------------ */

/* Forward the slave's queued messages ((status, category, text) tuples). */
static void drain_messages(Instance *inst) {
    PyObject *messages = p_PyObject_CallMethod(inst->slave, "_fmi_drain", NULL);
    if (!messages) {
        p_PyErr_Clear();
        return;
    }
    Py_ssize_t n = p_PySequence_Size(messages);
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *item = p_PySequence_GetItem(messages, k);
        PyObject *status = item ? p_PySequence_GetItem(item, 0) : NULL;
        PyObject *category = item ? p_PySequence_GetItem(item, 1) : NULL;
        PyObject *text = item ? p_PySequence_GetItem(item, 2) : NULL;
        if (status && category && text) {
            const char *c_category = p_PyUnicode_AsUTF8AndSize(category, NULL);
            const char *c_text = p_PyUnicode_AsUTF8AndSize(text, NULL);
            long long s = p_PyLong_AsLongLong(status);
            if (c_category && c_text)
                emit(inst, (fmi2Status)s, c_category, c_text);
        }
        p_PyErr_Clear();
        if (text) p_Py_DecRef(text);
        if (category) p_Py_DecRef(category);
        if (status) p_Py_DecRef(status);
        if (item) p_Py_DecRef(item);
    }
    p_Py_DecRef(messages);
}

/* The text of the pending Python exception (cleared). */
static void exception_text(char *out, size_t size) {
    PyObject *type = NULL, *value = NULL, *traceback = NULL;
    p_PyErr_Fetch(&type, &value, &traceback);
    PyObject *text = value ? p_PyObject_Str(value) : (type ? p_PyObject_Str(type) : NULL);
    const char *c_text = text ? p_PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    snprintf(out, size, "%s", c_text ? c_text : "unknown Python error");
    p_PyErr_Clear();
    if (text) p_Py_DecRef(text);
    if (type) p_Py_DecRef(type);
    if (value) p_Py_DecRef(value);
    if (traceback) p_Py_DecRef(traceback);
}

/* The status of a slave call's result (an int), its messages forwarded; a Python
 * exception becomes fmi2Error. The GIL must be held; `result` is consumed. */
static fmi2Status slave_status(Instance *inst, const char *call, PyObject *result) {
    fmi2Status status;
    if (!result) {
        char text[900];
        exception_text(text, sizeof text);
        drain_messages(inst);
        return fail(inst, "%s: internal error in the FMU's Python code: %s", call, text);
    }
    long long code = p_PyLong_AsLongLong(result);
    p_Py_DecRef(result);
    if (code == -1 && p_PyErr_Occurred()) {
        p_PyErr_Clear();
        code = fmi2Error;
    }
    drain_messages(inst);
    status = (code >= fmi2OK && code <= fmi2Error) ? (fmi2Status)code : fmi2Error;
    if (status == fmi2Error) enter_error(inst);
    return status;
}

/* Call the slave's method `name` through its dispatcher _fmi_call(name, *args). */
#define CALL_SLAVE(status, inst, call, format, ...) do { \
    PyGILState_STATE gil_ = p_PyGILState_Ensure(); \
    status = slave_status(inst, call, p_PyObject_CallMethod( \
        (inst)->slave, "_fmi_call", "s" format, __VA_ARGS__)); \
    p_PyGILState_Release(gil_); \
} while (0)

/* Read the buffer layout the slave declares: a sequence of integers
 * (reals, n_reals, integers, n_integers, booleans, n_booleans, variables, n_variables,
 *  clock, stop, step, step_dims, feedthrough, n_step_buffers, buffer_0, ...). */
#define LAYOUT_HEAD 14
static int read_layout(Instance *inst, char *problem, size_t size) {
    PyObject *layout = p_PyObject_CallMethod(inst->slave, "_fmi_layout", NULL);
    if (!layout) {
        exception_text(problem, size);
        return 0;
    }
    Py_ssize_t n = p_PySequence_Size(layout);
    long long values[LAYOUT_HEAD + MAX_STEP_BUFFERS];
    int ok = n >= LAYOUT_HEAD && n <= LAYOUT_HEAD + MAX_STEP_BUFFERS;
    for (Py_ssize_t k = 0; ok && k < n; k++) {
        PyObject *item = p_PySequence_GetItem(layout, k);
        values[k] = item ? p_PyLong_AsLongLong(item) : -1;
        if (item) p_Py_DecRef(item);
        if (p_PyErr_Occurred()) ok = 0;
    }
    p_Py_DecRef(layout);
    if (!ok || values[LAYOUT_HEAD - 1] != n - LAYOUT_HEAD || !values[8] || !values[9]) {
        p_PyErr_Clear();
        snprintf(problem, size, "the slave's buffer layout is malformed");
        return 0;
    }
    inst->reals = (double *)(intptr_t)values[0];
    inst->counts[TYPE_REAL] = values[1];
    inst->integers = (int32_t *)(intptr_t)values[2];
    inst->counts[TYPE_INTEGER] = values[3];
    inst->booleans = (int32_t *)(intptr_t)values[4];
    inst->counts[TYPE_BOOLEAN] = values[5];
    inst->variables = (int32_t *)(intptr_t)values[6];
    inst->n_variables = values[7];
    inst->clock = (double *)(intptr_t)values[8];
    inst->stop = (double *)(intptr_t)values[9];
    inst->step = (StepFunction)(intptr_t)values[10];
    inst->step_dims = (int64_t *)(intptr_t)values[11];
    inst->feedthrough = values[12] != 0;
    for (long long k = 0; k < values[LAYOUT_HEAD - 1]; k++)
        inst->step_buffers[k] = (double *)(intptr_t)values[LAYOUT_HEAD + k];
    return 1;
}

/* Re-read the layout after a call that may have replaced the slave's step buffers
 * (exit initialization, reset, set state); a failure is an error of that call. */
static fmi2Status refresh_layout(Instance *inst, const char *call) {
    char problem[1024];
    PyGILState_STATE gil = p_PyGILState_Ensure();
    int ok = read_layout(inst, problem, sizeof problem);
    p_PyGILState_Release(gil);
    return ok ? fmi2OK : fail(inst, "%s: %s", call, problem);
}

/* ------------------------------------------------------------------------------ */
/* FMI functions                                                                 */
/* ------------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static char *copy_string(const char *text) {
    size_t n = strlen(text) + 1;
    char *copy = malloc(n);
    if (copy) memcpy(copy, text, n);
    return copy;
}

/* The folder of a resource location URI (file:///path, file:/path or a path). */
static void resource_folder(const char *location, char *out, size_t size) {
    const char *path = location;
    if (strncmp(path, "file://", 7) == 0) {
        path += 7;
        if (strncmp(path, "localhost/", 10) == 0) path += 9;
    } else if (strncmp(path, "file:", 5) == 0) {
        path += 5;
    }
    size_t k = 0;
    for (const char *s = path; *s && k + 1 < size; s++) {
        if (s[0] == '%' && s[1] && s[2]) { /* percent-encoded byte */
            char hex[3] = {s[1], s[2], 0};
            out[k++] = (char)strtol(hex, NULL, 16);
            s += 2;
        } else {
            out[k++] = *s;
        }
    }
    while (k > 1 && out[k - 1] == '/') k--;
    out[k] = '\0';
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)visible;
    Instance scratch = {0};
    scratch.name = (char *)(instanceName ? instanceName : "");
    if (functions) {
        scratch.logger = functions->logger;
        scratch.environment = functions->componentEnvironment;
    }
    if (!instanceName || !*instanceName) {
        logf_(&scratch, fmi2Error, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        logf_(&scratch, fmi2Error, "fmi2Instantiate: %s supports co-simulation only (fmuType = %d)",
              PARAFMU_MODEL_IDENTIFIER, (int)fmuType);
        return NULL;
    }
    if (!fmuResourceLocation) {
        logf_(&scratch, fmi2Error, "fmi2Instantiate: fmuResourceLocation is missing");
        return NULL;
    }
    char resources[4096];
    resource_folder(fmuResourceLocation, resources, sizeof resources);
    if (!ensure_python(resources)) {
        logf_(&scratch, fmi2Error, "fmi2Instantiate: %s", python_problem);
        return NULL;
    }
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst || !(inst->name = copy_string(instanceName))) {
        free(inst);
        logf_(&scratch, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->logger = scratch.logger;
    inst->environment = scratch.environment;
    inst->logging_on = loggingOn != 0;
    inst->categories = ~0u;
    inst->state = INSTANTIATED;
    char problem[1024] = "";
    PyGILState_STATE gil = p_PyGILState_Ensure();
    PyObject *runtime = p_PyObject_CallMethod(bootstrap_load, "__call__", "si", resources,
                                              python_started_here);
    if (!runtime) {
        exception_text(problem, sizeof problem);
    } else {
        inst->slave = p_PyObject_CallMethod(runtime, "create", "sssi", resources, instanceName,
                                            fmuGUID ? fmuGUID : "", (int)inst->logging_on);
        p_Py_DecRef(runtime);
        if (!inst->slave) exception_text(problem, sizeof problem);
    }
    if (inst->slave) {
        drain_messages(inst);
        if (!read_layout(inst, problem, sizeof problem)) {
            p_Py_DecRef(inst->slave);
            inst->slave = NULL;
        }
    }
    p_PyGILState_Release(gil);
    if (!inst->slave) {
        logf_(inst, fmi2Error, "fmi2Instantiate: %s", problem);
        free(inst->name);
        free(inst);
        return NULL;
    }
    inst->dirty = 1;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    log_call(inst, "fmi2FreeInstance");
    PyGILState_STATE gil = p_PyGILState_Ensure();
    p_Py_DecRef(inst->slave);
    p_PyGILState_Release(gil);
    free(inst->name);
    free(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", MASK_SetDebugLogging)
    if (nCategories > 0 && !categories)
        return fail(inst, "fmi2SetDebugLogging: categories is NULL with nCategories = %zu",
                    nCategories);
    unsigned chosen = 0;
    for (size_t k = 0; k < nCategories; k++) {
        int index = categories[k] ? category_index(categories[k]) : -1;
        if (index < 0)
            return fail(inst, "fmi2SetDebugLogging: unknown log category '%s' (the FMU has "
                        "logStatusWarning, logStatusDiscard, logStatusError, "
                        "logStatusFatal, logCalls, logAll)", categories[k] ? categories[k] : "(null)");
        chosen |= 1u << index;
    }
    inst->logging_on = loggingOn != 0;
    if (nCategories == 0) {
        inst->categories = ~0u;
    } else if (chosen & (1u << category_index("logAll"))) {
        inst->categories = loggingOn ? ~0u : inst->categories & ~chosen;
    } else {
        inst->categories = loggingOn ? chosen | (1u << category_index("logAll")) : inst->categories & ~chosen;
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", MASK_SetupExperiment)
    if (!isfinite(startTime))
        return fail(inst, "fmi2SetupExperiment: startTime = %g: accepted a finite time [s]", startTime);
    /* the stop time is where computing must end (FMI 2.0 section 2.1.6): not before the
     * start (+inf is accepted: no end) */
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(inst, "fmi2SetupExperiment: stopTime = %.15g is before startTime = %.15g: "
                    "accepted a stop time >= the start time [s] (or stopTimeDefined = "
                    "fmi2False)", stopTime, startTime);
    fmi2Status status;
    CALL_SLAVE(status, inst, "fmi2SetupExperiment", "didd", "setup_experiment", startTime,
               (int)(stopTimeDefined != 0), stopTime, (double)(toleranceDefined ? tolerance : 0.0));
    return status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MASK_EnterInitializationMode)
    fmi2Status status;
    CALL_SLAVE(status, inst, "fmi2EnterInitializationMode", "", "enter_initialization_mode");
    if (status <= fmi2Warning) inst->state = INITIALIZATION_MODE;
    return status;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", MASK_ExitInitializationMode)
    fmi2Status status;
    CALL_SLAVE(status, inst, "fmi2ExitInitializationMode", "", "exit_initialization_mode");
    if (status <= fmi2Warning) {
        if (refresh_layout(inst, "fmi2ExitInitializationMode") != fmi2OK) return fmi2Error;
        inst->state = STEP_COMPLETE;
        inst->dirty = 0;
    } else if (status == fmi2Discard) {
        return fail(inst, "fmi2ExitInitializationMode: the model could not be initialised");
    }
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MASK_Terminate)
    fmi2Status status;
    CALL_SLAVE(status, inst, "fmi2Terminate", "", "terminate");
    if (status <= fmi2Warning) inst->state = TERMINATED;
    return status;
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", MASK_Reset)
    fmi2Status status;
    CALL_SLAVE(status, inst, "fmi2Reset", "", "reset");
    if (status <= fmi2Warning) {
        if (refresh_layout(inst, "fmi2Reset") != fmi2OK) return fmi2Error;
        inst->state = INSTANTIATED;
        inst->dirty = 1;
        inst->refused = 0;
    }
    return status;
}

/* -- get and set ---------------------------------------------------------------- */

/* The index in its buffer of value reference vr, checked to be of `type`. */
static int variable_index(Instance *inst, const char *call, fmi2ValueReference vr, int type) {
    if ((int64_t)vr >= inst->n_variables || inst->variables[3 * vr] != type) {
        fail(inst, "%s: value reference %u is not a %s variable of %s", call, vr,
             TYPE_NAMES[type], PARAFMU_MODEL_IDENTIFIER);
        return -1;
    }
    return inst->variables[3 * vr + 1];
}

/* Outputs calculated from the values set, on demand: in initialization mode, and for
 * a slave whose outputs are a direct feedthrough of its inputs (its `feedthrough`) in
 * step complete too, so that a get after a set sees the inputs just set. */
static fmi2Status calculate(Instance *inst, const char *call) {
    if (!inst->dirty) return fmi2OK;
    if (inst->state != INITIALIZATION_MODE && !(inst->feedthrough && inst->state == STEP_COMPLETE))
        return fmi2OK;
    fmi2Status status;
    CALL_SLAVE(status, inst, call, "", "calculate_values");
    if (status <= fmi2Warning) {
        status = refresh_layout(inst, call);
        inst->dirty = 0;
    }
    return status;
}

static int check_arrays(Instance *inst, const char *call, size_t nvr, const void *vr,
                        const void *value) {
    if (nvr > 0 && (!vr || !value)) {
        fail(inst, "%s: vr or value is NULL with nvr = %zu", call, nvr);
        return 0;
    }
    return 1;
}

#define GET_FUNCTION(Name, ctype, TYPE, buffer, convert) \
fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) { \
    BEGIN("fmi2Get" #Name, MASK_Get) \
    if (!check_arrays(inst, "fmi2Get" #Name, nvr, vr, value)) return fmi2Error; \
    fmi2Status status = calculate(inst, "fmi2Get" #Name); \
    if (status > fmi2Warning) return status; \
    for (size_t k = 0; k < nvr; k++) { \
        int index = variable_index(inst, "fmi2Get" #Name, vr[k], TYPE); \
        if (index < 0) return fmi2Error; \
        value[k] = convert(inst->buffer[index]); \
    } \
    return fmi2OK; \
}

#define AS_IS(v) (v)
#define AS_BOOLEAN(v) ((v) ? fmi2True : fmi2False)
GET_FUNCTION(Real, fmi2Real, TYPE_REAL, reals, AS_IS)
GET_FUNCTION(Integer, fmi2Integer, TYPE_INTEGER, integers, AS_IS)
GET_FUNCTION(Boolean, fmi2Boolean, TYPE_BOOLEAN, booleans, AS_BOOLEAN)

static int settable(Instance *inst, const char *call, fmi2ValueReference vr) {
    int kind = inst->variables[3 * vr + 2];
    if (kind < 0 || kind > KIND_NOT_SETTABLE) kind = KIND_NOT_SETTABLE;
    if (SET_MASK_OF_KIND[kind] & inst->state) return 1;
    PyGILState_STATE gil = p_PyGILState_Ensure();
    fmi2Status status = slave_status(inst, call, p_PyObject_CallMethod(
        inst->slave, "_fmi_call", "sIi", "refuse_set", vr, (inst->state & INITIALIZED) != 0));
    p_PyGILState_Release(gil);
    (void)status;
    enter_error(inst);
    return 0;
}

#define SET_FUNCTION(Name, ctype, TYPE, buffer, convert) \
fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const ctype value[]) { \
    BEGIN("fmi2Set" #Name, MASK_Set) \
    if (!check_arrays(inst, "fmi2Set" #Name, nvr, vr, value)) return fmi2Error; \
    for (size_t k = 0; k < nvr; k++) { /* all checked first: nothing half-set */ \
        if (variable_index(inst, "fmi2Set" #Name, vr[k], TYPE) < 0) return fmi2Error; \
        if (!settable(inst, "fmi2Set" #Name, vr[k])) return fmi2Error; \
    } \
    for (size_t k = 0; k < nvr; k++) \
        inst->buffer[inst->variables[3 * vr[k] + 1]] = convert(value[k]); \
    if (nvr > 0) inst->dirty = 1; \
    return fmi2OK; \
}

SET_FUNCTION(Real, fmi2Real, TYPE_REAL, reals, AS_IS)
SET_FUNCTION(Integer, fmi2Integer, TYPE_INTEGER, integers, AS_IS)
SET_FUNCTION(Boolean, fmi2Boolean, TYPE_BOOLEAN, booleans, AS_BOOLEAN)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN("fmi2GetString", MASK_Get)
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(inst, "fmi2GetString: value reference %u is not a String variable of %s (it has none)",
                vr ? vr[0] : 0u, PARAFMU_MODEL_IDENTIFIER);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN("fmi2SetString", MASK_Set)
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(inst, "fmi2SetString: value reference %u is not a String variable of %s (it has none)",
                vr ? vr[0] : 0u, PARAFMU_MODEL_IDENTIFIER);
}

/* -- stepping ------------------------------------------------------------------- */

/* A step ending at `end` computes past the stop time `stop` (+inf: none) unless it
 * overshoots by round-off only: by at most 1e-9 max(1 s, |stop|, |end|), the relative
 * tolerance of Python's math.isclose, to which fmpy (for one) steps onto the stop time. */
#define STOP_TIME_ROUNDOFF 1e-9
static int past_stop_time(double end, double stop) {
    return end > stop &&
           end - stop > STOP_TIME_ROUNDOFF * fmax(1.0, fmax(fabs(stop), fabs(end)));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi2DoStep", MASK_DoStep)
    double t = currentCommunicationPoint, h = communicationStepSize;
    if (!isfinite(t))
        return fail(inst, "fmi2DoStep: currentCommunicationPoint = %g: accepted a finite time [s]", t);
    if (!(h > 0.0) || !isfinite(h))
        return fail(inst, "fmi2DoStep: communicationStepSize = %g: accepted > 0 [s], finite", h);
    if (past_stop_time(t + h, *inst->stop))
        return fail(inst, "fmi2DoStep: computing past the stop time: the step from t = %.15g s "
                    "over %.15g s ends at %.15g s, after stopTime = %.15g s of "
                    "fmi2SetupExperiment (FMI 2.0 section 2.1.6: fmi2Error)", t, h, t + h,
                    *inst->stop);
    fmi2Status status;
    if (inst->step) {
        int32_t code = inst->step(inst->step_buffers, inst->step_dims, t, h);
        if (code == 0) {
            inst->state = STEP_COMPLETE;
            inst->refused = 0;
            return fmi2OK;
        }
        /* refused: the slave says why, and which status it is */
        CALL_SLAVE(status, inst, "fmi2DoStep", "idd", "step_refused", (int)code, t, h);
    } else {
        CALL_SLAVE(status, inst, "fmi2DoStep", "dd", "do_step", t, h);
    }
    if (status == fmi2OK || status == fmi2Warning) inst->state = STEP_COMPLETE;
    else if (status == fmi2Discard) inst->state = STEP_FAILED;
    inst->refused = status == fmi2Discard;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN("fmi2CancelStep", MASK_CancelStep)
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN("fmi2GetStatus", MASK_GetStatus)
    (void)s;
    (void)value;
    return fmi2Discard; /* no asynchronous steps: there is no pending status */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN("fmi2GetRealStatus", MASK_GetStatus)
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = inst->clock ? *inst->clock : 0.0;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN("fmi2GetIntegerStatus", MASK_GetStatus)
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN("fmi2GetBooleanStatus", MASK_GetStatus)
    if (s != fmi2Terminated || !value) return fmi2Discard;
    /* after a refused step the slave asks the master to end the run (fmpy, for one,
     * retries the step for ever otherwise); the master may instead restore an FMU
     * state taken before the step (fmi2SetFMUstate) and step again from there */
    *value = inst->refused ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    BEGIN("fmi2GetStringStatus", MASK_GetStatus)
    (void)s;
    (void)value;
    return fmi2Discard;
}

/* -- FMU state: the slave's bytes, with the state machine's state ---------------- */

typedef struct {
    char magic[8]; /* "PARAFMU\1" */
    int32_t state;
    int32_t reserved;
    uint64_t size;
    char data[];
} SavedState;

static const char MAGIC[8] = {'P', 'A', 'R', 'A', 'F', 'M', 'U', 1};

/* A new saved state from the slave's bytes `payload` (a Python bytes object). */
static SavedState *saved_from(PyObject *payload, int state) {
    char *data;
    Py_ssize_t size;
    if (p_PyBytes_AsStringAndSize(payload, &data, &size) != 0) return NULL;
    SavedState *saved = malloc(sizeof *saved + (size_t)size);
    if (!saved) return NULL;
    memcpy(saved->magic, MAGIC, sizeof MAGIC);
    saved->state = state;
    saved->reserved = 0;
    saved->size = (uint64_t)size;
    memcpy(saved->data, data, (size_t)size);
    return saved;
}

/* The states an FMU state can be taken in, and restored to: every one entered. */
static int valid_machine_state(int32_t state) {
    return state == INSTANTIATED || state == INITIALIZATION_MODE || state == STEP_COMPLETE ||
           state == STEP_FAILED || state == TERMINATED || state == ERROR_STATE;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", MASK_GetFMUstate)
    if (!FMUstate) return fail(inst, "fmi2GetFMUstate: FMUstate is NULL");
    PyGILState_STATE gil = p_PyGILState_Ensure();
    PyObject *payload = p_PyObject_CallMethod(inst->slave, "_fmi_get_state", NULL);
    SavedState *saved = payload ? saved_from(payload, inst->state) : NULL;
    fmi2Status status = fmi2OK;
    if (!saved) {
        char text[900] = "out of memory";
        if (p_PyErr_Occurred()) exception_text(text, sizeof text);
        status = fail(inst, "fmi2GetFMUstate: %s", text);
    }
    if (payload) p_Py_DecRef(payload);
    drain_messages(inst);
    p_PyGILState_Release(gil);
    if (status != fmi2OK) return status;
    if (*FMUstate) free(*FMUstate); /* FMI: a given state is overwritten */
    *FMUstate = saved;
    return fmi2OK;
}

/* Check the state's frame; the slave checks its content. */
static fmi2Status check_saved(Instance *inst, const char *call, const SavedState *saved, size_t size) {
    if (!saved) return fail(inst, "%s: FMUstate is NULL", call);
    if (size < sizeof *saved || memcmp(saved->magic, MAGIC, sizeof MAGIC) != 0 ||
        saved->size != size - sizeof *saved || !valid_machine_state(saved->state))
        return fail(inst, "%s: not an FMU state of %s (wrong size or header)", call,
                    PARAFMU_MODEL_IDENTIFIER);
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", MASK_SetFMUstate)
    SavedState *saved = (SavedState *)FMUstate;
    if (!saved) return fail(inst, "fmi2SetFMUstate: FMUstate is NULL");
    if (check_saved(inst, "fmi2SetFMUstate", saved, sizeof *saved + saved->size) != fmi2OK)
        return fmi2Error;
    PyGILState_STATE gil = p_PyGILState_Ensure();
    PyObject *payload = p_PyBytes_FromStringAndSize(saved->data, (Py_ssize_t)saved->size);
    fmi2Status status = slave_status(inst, "fmi2SetFMUstate", payload ? p_PyObject_CallMethod(
        inst->slave, "_fmi_call", "sO", "set_state", payload) : NULL);
    if (payload) p_Py_DecRef(payload);
    p_PyGILState_Release(gil);
    if (status <= fmi2Warning && refresh_layout(inst, "fmi2SetFMUstate") != fmi2OK)
        return fmi2Error;
    if (status <= fmi2Warning) {
        /* back to the state the FMU state was taken in ("fmi2SetFMUstate transitions to
         * the given state", the figure of section 4.2.4): from stepFailed or error, one
         * taken in stepComplete continues the run */
        inst->refused = saved->state == STEP_FAILED;
        inst->state = saved->state;
        inst->dirty = saved->state == INSTANTIATED || saved->state == INITIALIZATION_MODE;
    } else {
        status = fmi2Error;
        enter_error(inst);
    }
    return status;
}

/* A host that passes the state itself instead of its address (fmusim 0.0.x with
 * --final-fmu-state-file) is recognised: FMUstate then points at a state's header.
 * Its first bytes, the magic "PARAFMU\1", read as a pointer (0x01554d4641524150 on a
 * little-endian machine) are no valid 64-bit user-space address, so no real
 * fmi2FMUstate variable holds them. That state is freed (the host's variable cannot be
 * cleared) and a warning logged (category logStatusWarning); the call returns
 * fmi2OK, as fmusim ends its run on a warning. A state's magic is wiped before it is
 * freed, so a stale copy of it is never taken for a state again. */
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", MASK_FreeFMUstate)
    if (!FMUstate) return fmi2OK;
    SavedState *saved;
    if (sizeof(void *) >= sizeof MAGIC && memcmp(FMUstate, MAGIC, sizeof MAGIC) == 0) {
        saved = (SavedState *)FMUstate;
        logf_(inst, fmi2Warning, "fmi2FreeFMUstate: given the FMU state itself, not the "
              "address of the host's fmi2FMUstate variable (FMI 2.0: fmi2FMUstate *); freed "
              "it, the host's variable still holds its address");
    } else {
        saved = (SavedState *)*FMUstate;
        *FMUstate = NULL;
    }
    if (saved) {
        memset(saved->magic, 0, sizeof saved->magic);
        free(saved);
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", MASK_SerializeFMUstate)
    SavedState *saved = (SavedState *)FMUstate;
    if (!saved || !size) return fail(inst, "fmi2SerializedFMUstateSize: FMUstate or size is NULL");
    *size = sizeof *saved + saved->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    BEGIN("fmi2SerializeFMUstate", MASK_SerializeFMUstate)
    SavedState *saved = (SavedState *)FMUstate;
    if (!saved || !serializedState) return fail(inst, "fmi2SerializeFMUstate: FMUstate or buffer is NULL");
    if (size < sizeof *saved + saved->size)
        return fail(inst, "fmi2SerializeFMUstate: buffer of %zu bytes, %zu needed", size,
                    (size_t)(sizeof *saved + saved->size));
    memcpy(serializedState, saved, sizeof *saved + saved->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", MASK_SerializeFMUstate)
    if (!serializedState || !FMUstate)
        return fail(inst, "fmi2DeSerializeFMUstate: serializedState or FMUstate is NULL");
    SavedState header;
    if (size < sizeof header)
        return fail(inst, "fmi2DeSerializeFMUstate: not an FMU state of %s (%zu bytes)",
                    PARAFMU_MODEL_IDENTIFIER, size);
    memcpy(&header, serializedState, sizeof header);
    if (check_saved(inst, "fmi2DeSerializeFMUstate", &header, size) != fmi2OK) return fmi2Error;
    /* the slave checks the content now, so a garbled state never reaches SetFMUstate */
    PyGILState_STATE gil = p_PyGILState_Ensure();
    PyObject *payload = p_PyBytes_FromStringAndSize(serializedState + sizeof header,
                                                    (Py_ssize_t)header.size);
    fmi2Status status = slave_status(inst, "fmi2DeSerializeFMUstate", payload ? p_PyObject_CallMethod(
        inst->slave, "_fmi_call", "sO", "check_state", payload) : NULL);
    if (payload) p_Py_DecRef(payload);
    p_PyGILState_Release(gil);
    if (status > fmi2Warning) {
        enter_error(inst);
        return fmi2Error;
    }
    SavedState *saved = malloc(size);
    if (!saved) return fail(inst, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(saved, serializedState, size);
    if (*FMUstate) free(*FMUstate);
    *FMUstate = saved;
    return fmi2OK;
}

/* -- not supported (capability flags false) -------------------------------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    BEGIN("fmi2GetDirectionalDerivative", MASK_GetDirectionalDerivative)
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return fail(inst, "fmi2GetDirectionalDerivative: not provided by %s "
                "(providesDirectionalDerivative=false)", PARAFMU_MODEL_IDENTIFIER);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    BEGIN("fmi2SetRealInputDerivatives", MASK_SetRealInputDerivatives)
    (void)vr, (void)nvr, (void)order, (void)value;
    return fail(inst, "fmi2SetRealInputDerivatives: not provided by %s "
                "(canInterpolateInputs=false)", PARAFMU_MODEL_IDENTIFIER);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    BEGIN("fmi2GetRealOutputDerivatives", MASK_GetRealOutputDerivatives)
    (void)vr, (void)nvr, (void)order, (void)value;
    return fail(inst, "fmi2GetRealOutputDerivatives: not provided by %s "
                "(maxOutputDerivativeOrder=0)", PARAFMU_MODEL_IDENTIFIER);
}
