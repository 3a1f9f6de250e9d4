/* imekf: the glue of software-in-the-loop runs (imekf.export.sil), compiled with the
 * exported imekf_ekf.c (-DIMEKF_EKF_ACCELERATION=1) into one host shared library that
 * the drive loop calls each sample. Not part of the export. Its functions take and give
 * doubles in either precision of the filter, so that one compiled drive loop calls both:
 * the inputs are rounded to imekf_real once, as a firmware's would be, and the state is
 * written back as doubles (exactly). */
#include "imekf_ekf.h"

/* The reals of imekf_ekf_state: x (5), the lower triangle of P (15), innovation (2). */
#define IMEKF_SIL_REALS 22

static void copy_out(const imekf_ekf_state *s, double out[IMEKF_SIL_REALS])
{
    int i;
    for (i = 0; i < 5; ++i) {
        out[i] = (double)s->x[i];
    }
    for (i = 0; i < 15; ++i) {
        out[5 + i] = (double)s->p[i];
    }
    out[20] = (double)s->innovation[0];
    out[21] = (double)s->innovation[1];
}

/* Bytes of the state the caller allocates. */
int imekf_sil_state_bytes(void) { return (int)sizeof(imekf_ekf_state); }

/* imekf_ekf_init, the state copied to out. */
void imekf_sil_init(imekf_ekf_state *s, double out[IMEKF_SIL_REALS])
{
    imekf_ekf_init(s);
    copy_out(s, out);
}

/* Set the estimate x (5 doubles, rounded to imekf_real), the covariance kept. */
void imekf_sil_set_estimate(imekf_ekf_state *s, const double x[5], double out[IMEKF_SIL_REALS])
{
    int i;
    for (i = 0; i < 5; ++i) {
        s->x[i] = (imekf_real)x[i];
    }
    copy_out(s, out);
}

/* imekf_ekf_step_accelerating, the state copied to out; returns its status. */
int imekf_sil_step(imekf_ekf_state *s, double u_alpha, double u_beta, double i_alpha,
                   double i_beta, double acceleration, double out[IMEKF_SIL_REALS])
{
    int status = imekf_ekf_step_accelerating(s, (imekf_real)u_alpha, (imekf_real)u_beta,
                                             (imekf_real)i_alpha, (imekf_real)i_beta,
                                             (imekf_real)acceleration);
    copy_out(s, out);
    return status;
}
