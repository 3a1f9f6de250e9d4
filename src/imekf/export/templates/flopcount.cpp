// imekf: count the operations of one step of the generated filter (see flopcount.hpp).
// Usage: flopcount SPEED; prints JSON counts of a step from the state
// [1, -0.5, 0.6, 0.3, w] with P0 and w = 150 rad/s (series path) and w = SPEED.
#include <stdio.h>
#include <stdlib.h>

#include "imekf_ekf.h"

flop_counts g_counts;

static void count_step(double w, const char *name, const char *separator)
{
    imekf_ekf_state s;
    flop_counts zero = {0, 0, 0, 0, 0};
    int status;
    imekf_ekf_init(&s);
    s.x[0] = 1.0; s.x[1] = -0.5; s.x[2] = 0.6; s.x[3] = 0.3; s.x[4] = w;
    g_counts = zero;
    status = imekf_ekf_step(&s, 100.0, -40.0, 1.1, -0.4);
    if (status != IMEKF_EKF_OK) {
        fprintf(stderr, "counted step failed with status %d\n", status);
        exit(1);
    }
    printf("\"%s\": {\"add\": %ld, \"mul\": %ld, \"div\": %ld, \"sqrt\": %ld, \"call\": %ld}%s",
           name, g_counts.add, g_counts.mul, g_counts.div, g_counts.sqrt, g_counts.call,
           separator);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: flopcount SPEED\n");
        return 2;
    }
    printf("{");
    count_step(150.0, "series", ", ");
    count_step(atof(argv[1]), "closed_form", "}\n");
    return 0;
}
