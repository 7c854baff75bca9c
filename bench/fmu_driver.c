/* Drive an unpacked FMI 3.0 Co-Simulation FMU from C: replay one Float64 array input and step, timing only the
 * stepping loop (one fmi3SetFloat64 and one fmi3DoStep per communication step), as bench/robot_dynamics.cpp
 * times the bare step. This puts the robot FMU's own step beside the bare step without Python in between.
 *
 *   fmu_driver LIBRARY RESOURCE_PATH TOKEN VALUE_REFERENCE STEP_S REPEATS < references
 *
 * RESOURCE_PATH is the unpacked resources/ folder with a trailing slash (FMI 3.0 passes a path, not a URI).
 * references: whitespace-separated rows of the input's values, one row per communication step (the row length is
 * the number of values divided by the number of rows, given by the first line: "ROWS COLUMNS").
 * Prints {"us_per_do_step": [...one per repeat...]} on stdout; a failing call exits 1 with a message on stderr.
 */
#include <dlfcn.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void *(*Instantiate)(const char *, const char *, const char *, bool, bool, bool, bool,
                             const unsigned *, size_t, void *, void *, void *);
typedef int (*EnterInitialization)(void *, bool, double, double, bool, double);
typedef int (*Unary)(void *);
typedef int (*SetFloat64)(void *, const unsigned *, size_t, const double *, size_t);
typedef int (*DoStep)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef void (*FreeInstance)(void *);

static void *symbol(void *library, const char *name) {
    void *found = dlsym(library, name);
    if (!found) {
        fprintf(stderr, "fmu_driver: the library does not export %s\n", name);
        exit(1);
    }
    return found;
}

static void check(int status, const char *call, long step) {
    if (status > 1) {   /* Discard, Error, Fatal */
        fprintf(stderr, "fmu_driver: %s returned status %d at communication step %ld\n", call, status, step);
        exit(1);
    }
}

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: fmu_driver LIBRARY RESOURCE_PATH TOKEN VALUE_REFERENCE STEP_S REPEATS < references\n");
        return 2;
    }
    const unsigned vr = (unsigned)strtoul(argv[4], NULL, 10);
    const double step_s = atof(argv[5]);
    const int repeats = atoi(argv[6]);
    long rows = 0, columns = 0;
    if (scanf("%ld %ld", &rows, &columns) != 2 || rows <= 0 || columns <= 0) {
        fprintf(stderr, "fmu_driver: the references start with a line 'ROWS COLUMNS'\n");
        return 2;
    }
    double *references = malloc(sizeof(double) * (size_t)(rows * columns));
    for (long i = 0; i < rows * columns; i++) {
        if (scanf("%lf", &references[i]) != 1) {
            fprintf(stderr, "fmu_driver: %ld values expected, %ld read\n", rows * columns, i);
            return 2;
        }
    }
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "fmu_driver: %s\n", dlerror());
        return 1;
    }
    const Instantiate instantiate = (Instantiate)symbol(library, "fmi3InstantiateCoSimulation");
    const EnterInitialization enter = (EnterInitialization)symbol(library, "fmi3EnterInitializationMode");
    const Unary exit_initialization = (Unary)symbol(library, "fmi3ExitInitializationMode");
    const SetFloat64 set = (SetFloat64)symbol(library, "fmi3SetFloat64");
    const DoStep do_step = (DoStep)symbol(library, "fmi3DoStep");
    const FreeInstance free_instance = (FreeInstance)symbol(library, "fmi3FreeInstance");
    printf("{\"us_per_do_step\": [");
    for (int r = 0; r < repeats; r++) {
        void *instance = instantiate("fmu_driver", argv[3], argv[2], false, false, false, false, NULL, 0, NULL, NULL,
                                     NULL);
        if (!instance) {
            fprintf(stderr, "fmu_driver: fmi3InstantiateCoSimulation returned NULL\n");
            return 1;
        }
        check(enter(instance, false, 0.0, 0.0, false, 0.0), "fmi3EnterInitializationMode", 0);
        check(exit_initialization(instance), "fmi3ExitInitializationMode", 0);
        bool event, terminate, early;
        double last;
        const double started = now_s();
        for (long n = 0; n < rows; n++) {
            check(set(instance, &vr, 1, &references[n * columns], (size_t)columns), "fmi3SetFloat64", n);
            /* t_n = n h, as the master computes it (never accumulated) */
            check(do_step(instance, (double)n * step_s, step_s, true, &event, &terminate, &early, &last),
                  "fmi3DoStep", n);
        }
        const double wall_s = now_s() - started;
        printf("%s%.4f", r ? ", " : "", wall_s / (double)rows * 1e6);
        free_instance(instance);
    }
    printf("]}\n");
    free(references);
    return 0;
}
