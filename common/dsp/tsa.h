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
 *
 * McFadden's planet separation (McFadden 1991, JSV 144(1); gw_tsa_planets): a ring sensor hears
 * planet p best when it passes, at carrier angle sensor_rev - p / N (planet p sits p / N of a
 * turn ahead of planet 1 on the carrier, so it reaches the sensor that much earlier). Each revolution's stretch
 * around that angle, weighted by a Hann window of window_rev carrier revolutions, is added to
 * planet p's average at the planet's own angle frac(Zr (theta - p/N) / Zp) (the planet turns
 * Zr / Zp times per carrier revolution relative to the carrier, one tooth per mesh), so that
 * over Zp / gcd revolutions every planet tooth is seen and each planet gets its own
 * tooth-synchronous average. The sun gets one average from all windows at its own angle
 * frac(p/N - Zr theta / Zs), the sun point facing planet p. Angles are carrier revolutions
 * from the signal's start: the carrier's phase must be known (a carrier tacho with one pulse
 * at the reference mark).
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

struct gw_tsa_planet_opts {
	int zs, zp, zr, n_planets;
	double sensor_rev;      /* carrier angle where planet 1 faces the sensor, revolutions */
	double window_rev;      /* Hann window width, carrier revolutions; 0: 1 / n_planets */
	size_t spr_out;         /* samples per planet (and sun) revolution of the averages */
};

/* x: n_revs * spr carrier-domain samples. planet_avg: n_planets * spr_out doubles (planet p
 * at p * spr_out; may be NULL), sun_avg: spr_out doubles (may be NULL), work: (n_planets + 1) * spr_out
 * doubles of scratch (no allocation here). -EINVAL on bad options. Bins no window reached are
 * 0. */
int gw_tsa_planets(const float *x, size_t spr, size_t n_revs, const struct gw_tsa_planet_opts *o,
		   double *planet_avg, double *sun_avg, double *work);

#endif
