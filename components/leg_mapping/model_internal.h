/* Private state of the leg-mapping FMU: none (its outputs are a function of its inputs and parameters). */
#ifndef MODEL_INTERNAL_H
#define MODEL_INTERNAL_H

typedef struct {
    int unused;
} ModelInternal;

#endif
