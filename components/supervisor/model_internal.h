/* Private state of the supervisor FMU (part of the saved FMU state). */
#ifndef MODEL_INTERNAL_H
#define MODEL_INTERNAL_H

#include "supervisor_layout.h"

typedef struct {
    double filtered_velocity, filtered_pitch;
    int mode;                   /* 0 easy, 1 climb, 2 slow (incline); 3 expected, 4 fallback (performance) */
    double in_mode_s;           /* time in the current mode */
    double slow_s;              /* time the filtered velocity has stayed below slow_velocity on level ground */
    double heading_integral;    /* integral of the heading error, rad s */
    double filtered_heading_error;  /* the heading error, low-passed on the circle, rad */
    int gait;                   /* the performance criterion's gait (-1: not chosen yet) */
    double failed_s[N_GAITS];        /* time left on each gait's failure mark (performance criterion) */
    double failed_m[N_GAITS];        /* distance left on it */
    int last_gait;              /* the gait output of the last step (a change resets the crab estimate) */
    double crab_rad;            /* the line follower's crab-angle estimate */
    double cross_track_m;       /* the line follower's distance left of the line */
} ModelInternal;

#endif
