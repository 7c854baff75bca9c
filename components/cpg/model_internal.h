/* Private state of the CPG FMU (part of the saved FMU state). */
#ifndef MODEL_INTERNAL_H
#define MODEL_INTERNAL_H

#include "cpg_layout.h"

/* Inputs and parameters that the coefficient vector p depends on; p is recomputed when they change. */
#define N_COEFFICIENT_KEYS 10

typedef struct {
    double z[N_STEP_STATES];          /* 36 oscillator states + shaping duty factor */
    double p[N_COEFFICIENTS];         /* coefficients for z's right-hand side */
    double p_key[N_COEFFICIENT_KEYS]; /* the values p was computed from */
    int p_valid;
} ModelInternal;

#endif
