/* The structural transfer path from the gear excitation to a ring accelerometer, and the
 * anti-alias filter in front of the output decimation.
 *
 * Path: y = direct_gain * x + sum_i gain_i * B_i(x), B_i the resonance of mode i,
 *   B_i(s) = 2 zeta_i w_i s / (s^2 + 2 zeta_i w_i s + w_i^2)   (1 at w_i, 0 at DC and infinity)
 * discretised by the bilinear transform prewarped at w_i (exact peak frequency and gain).
 * Anti-alias: 8th-order Butterworth low-pass (four biquads). Both are linear and
 * time-invariant, so they commute: the anti-alias filter runs at the integration rate
 * (gw_path_aa_step), the modes after decimation at the output rate (gw_path_modes_step).
 * Biquads in transposed direct form II. No allocation; the step functions are the hot path. */
#ifndef GW_STRUCTURE_H
#define GW_STRUCTURE_H

#include "conf/config.h"

struct gw_biquad {
	double b0, b1, b2, a1, a2;
	double z1, z2;
};

#define GW_AA_SECTIONS 4

struct gw_path {
	size_t n_modes;
	struct gw_biquad mode[GW_DLIST_MAX];
	double gain[GW_DLIST_MAX];
	double direct;
	struct gw_biquad aa[GW_AA_SECTIONS];
};

/* Modes at fs_out_hz, anti-alias at fs_in_hz. -EINVAL when a mode is not below fs_out / 2 or
 * the cut-off not below fs_in / 2. */
int gw_path_init(struct gw_path *p, const struct gw_structure_cfg *s, double fs_out_hz,
		 double fs_in_hz, double aa_cut_hz);

/* Unity-peak band-pass at f0 with damping ratio zeta; low-pass at fc with quality q. */
void gw_biquad_bandpass(struct gw_biquad *b, double f0_hz, double zeta, double fs_hz);
void gw_biquad_lowpass(struct gw_biquad *b, double fc_hz, double q, double fs_hz);

static inline double gw_biquad_step(struct gw_biquad *b, double x)
{
	const double y = b->b0 * x + b->z1;

	b->z1 = b->b1 * x - b->a1 * y + b->z2;
	b->z2 = b->b2 * x - b->a2 * y;
	return y;
}

static inline double gw_path_aa_step(struct gw_path *p, double x)
{
	for (int i = 0; i < GW_AA_SECTIONS; i++)
		x = gw_biquad_step(&p->aa[i], x);
	return x;
}

static inline double gw_path_modes_step(struct gw_path *p, double x)
{
	double y = p->direct * x;

	for (size_t i = 0; i < p->n_modes; i++)
		y += p->gain[i] * gw_biquad_step(&p->mode[i], x);
	return y;
}

#endif
