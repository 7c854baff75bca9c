/* Private state of the CPG FMU (part of the saved FMU state). */
#ifndef MODEL_INTERNAL_H
#define MODEL_INTERNAL_H

#include "cpg_layout.h"

/* Inputs and parameters that the coefficient vector p depends on; p is recomputed when they change. */
#define N_COEFFICIENT_KEYS 13

typedef struct {
    double z[N_STEP_STATES];          /* 36 oscillator states + shaping duty factor */
    double p[N_COEFFICIENTS];         /* coefficients for z's right-hand side */
    double p_key[N_COEFFICIENT_KEYS]; /* the values p was computed from */
    int p_valid;
    /* gait transitions: the hips' target phases move from phase_from to phase_to */
    int gait_now;                     /* the gait the targets are moving to (or on) */
    double phase_from[6], phase_to[6];
    double transition_elapsed;        /* s since the last gait change; < 0: none under way */
    double ease_elapsed;              /* s since the raised coupling began to ease back; < 0: not yet */
    /* limb relock (limb_relock): the limb layer's coupling raised while it is off its pattern */
    double limb_boost;                /* weight of the raised limb coupling, 0..1 */
    double limb_ease_elapsed;         /* s since it began to ease back; < 0: held (or idle at weight 0) */
    int limb_locked;                  /* idle and on the pattern of limb_locked_phase: nothing to check */
    double limb_locked_phase[2];      /* phi_hk, phi_ka when it locked */
    /* the rate limit of a gait transition: the signals given out minus the network's (0 but after one) */
    double signal_gap[N_JOINTS];
} ModelInternal;

#endif
