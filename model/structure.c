#include "structure.h"

#include <errno.h>
#include <math.h>
#include <string.h>

/* Coefficients after R. Bristow-Johnson's Audio EQ Cookbook (bilinear, prewarped). */
void gw_biquad_bandpass(struct gw_biquad *b, double f0_hz, double zeta, double fs_hz)
{
	const double w0 = 2.0 * M_PI * f0_hz / fs_hz, q = 1.0 / (2.0 * zeta);
	const double alpha = sin(w0) / (2.0 * q), a0 = 1.0 + alpha;

	*b = (struct gw_biquad){
		.b0 = alpha / a0, .b1 = 0.0, .b2 = -alpha / a0,
		.a1 = -2.0 * cos(w0) / a0, .a2 = (1.0 - alpha) / a0,
	};
}

void gw_biquad_lowpass(struct gw_biquad *b, double fc_hz, double q, double fs_hz)
{
	const double w0 = 2.0 * M_PI * fc_hz / fs_hz, alpha = sin(w0) / (2.0 * q);
	const double a0 = 1.0 + alpha, c = cos(w0);

	*b = (struct gw_biquad){
		.b0 = (1.0 - c) / 2.0 / a0, .b1 = (1.0 - c) / a0, .b2 = (1.0 - c) / 2.0 / a0,
		.a1 = -2.0 * c / a0, .a2 = (1.0 - alpha) / a0,
	};
}

int gw_path_init(struct gw_path *p, const struct gw_structure_cfg *s, double fs_out_hz,
		 double fs_in_hz, double aa_cut_hz)
{
	const double fs_hz = fs_out_hz;

	memset(p, 0, sizeof *p);
	if (!(aa_cut_hz > 0) || !(aa_cut_hz < fs_in_hz / 2.0) || s->mode_hz.n > GW_DLIST_MAX)
		return -EINVAL;
	p->n_modes = s->mode_hz.n;
	p->direct = s->direct_gain;
	for (size_t i = 0; i < p->n_modes; i++) {
		const double zeta = s->mode_damping.v[s->mode_damping.n == 1 ? 0 : i];

		if (!(s->mode_hz.v[i] < fs_hz / 2.0))
			return -EINVAL;
		gw_biquad_bandpass(&p->mode[i], s->mode_hz.v[i], zeta, fs_hz);
		p->gain[i] = s->mode_gain.v[s->mode_gain.n == 1 ? 0 : i];
	}
	/* Butterworth poles: Q_k = 1 / (2 cos((2k - 1) pi / 16)) */
	for (int k = 1; k <= GW_AA_SECTIONS; k++)
		gw_biquad_lowpass(&p->aa[k - 1], aa_cut_hz,
				  1.0 / (2.0 * cos((2 * k - 1) * M_PI / (4.0 * GW_AA_SECTIONS))), fs_in_hz);
	return 0;
}
