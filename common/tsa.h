/* Time-synchronous average and its regular, residual and difference signals.
 *
 * The TSA of an angle-domain signal with spr samples per revolution of a shaft is the mean of
 * its n_revs revolutions; incoherent noise falls by 1 / sqrt(n_revs). Components of the TSA
 * sit at integer orders of that shaft, so the signals below are cut out of its FFT
 * (orders 0 .. spr/2):
 *   regular    = shaft orders 1..n_shaft_harmonics, the mesh harmonics m * mesh_order
 *                (m >= 1, below spr/2) and their first n_sidebands sidebands at +/-1 order
 *                each side (Lebold et al. 2000; MATLAB tsaregular)
 *   residual   = TSA minus shaft orders and mesh harmonics (sidebands kept; tsaresidual)
 *   difference = TSA minus regular (tsadifference)
 * The mean (order 0) is removed from all three. mesh_order must be an integer order of the
 * shaft (Zr for the carrier of a held-ring stage).
 *
 * (McFadden's planet-separated averages are not implemented yet.)
 */
#ifndef GW_TSA_H
#define GW_TSA_H

#include <stddef.h>

struct gw_tsa_opts {
	size_t spr;               /* samples per revolution of the averaged shaft */
	int mesh_order;           /* integer mesh order of that shaft */
	int n_shaft_harmonics;    /* shaft orders 1..n counted as regular (Lebold: the shaft
				   * frequency and its low harmonics); gearwatch uses 2 */
	int n_sidebands;          /* first-order sidebands kept in the regular signal */
};

struct gw_tsa;

/* -EINVAL (spr < 8, mesh order not below spr / 2), -ENOMEM. */
int gw_tsa_new(const struct gw_tsa_opts *o, struct gw_tsa **out);
void gw_tsa_free(struct gw_tsa *t);

/* avg[spr] = mean over n_revs revolutions of x (n_revs * spr samples). */
void gw_tsa_average(const float *x, size_t spr, size_t n_revs, double *avg);

/* regular, residual, difference: spr doubles each (any may be NULL). amp (spr/2 + 1, may be
 * NULL): the TSA's peak amplitude spectrum, bin i = order i. */
void gw_tsa_signals(struct gw_tsa *t, const double *avg, double *regular, double *residual,
		    double *difference, double *amp);

#endif
