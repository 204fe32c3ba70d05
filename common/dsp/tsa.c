#include "tsa.h"

#include <errno.h>
#include <fftw3.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct gw_tsa {
	struct gw_tsa_opts o;
	double *in, *out;
	fftw_complex *spec, *work;
	unsigned char *keep_reg, *keep_res; /* per bin: part of regular / removed for residual */
	fftw_plan fwd, inv;
};

int gw_tsa_new(const struct gw_tsa_opts *o, struct gw_tsa **out)
{
	struct gw_tsa *t;
	const size_t nb = o->spr / 2 + 1;

	if (o->spr < 8 || o->mesh_order < 1 || (size_t)o->mesh_order >= o->spr / 2 ||
	    o->n_shaft_harmonics < 0 || o->n_sidebands < 0)
		return -EINVAL;
	t = calloc(1, sizeof *t);
	if (!t)
		return -ENOMEM;
	t->o = *o;
	t->in = fftw_alloc_real(o->spr);
	t->out = fftw_alloc_real(o->spr);
	t->spec = fftw_alloc_complex(nb);
	t->work = fftw_alloc_complex(nb);
	t->keep_reg = calloc(nb, 1);
	t->keep_res = calloc(nb, 1);
	if (!t->in || !t->out || !t->spec || !t->work || !t->keep_reg || !t->keep_res) {
		gw_tsa_free(t);
		return -ENOMEM;
	}
	t->fwd = fftw_plan_dft_r2c_1d((int)o->spr, t->in, t->spec, FFTW_ESTIMATE);
	t->inv = fftw_plan_dft_c2r_1d((int)o->spr, t->work, t->out, FFTW_ESTIMATE);
	if (!t->fwd || !t->inv) {
		gw_tsa_free(t);
		return -ENOMEM;
	}
	for (int i = 1; i <= o->n_shaft_harmonics && (size_t)i < nb; i++)
		t->keep_reg[i] = t->keep_res[i] = 1;
	for (size_t m = (size_t)o->mesh_order; m < nb; m += (size_t)o->mesh_order) {
		t->keep_reg[m] = t->keep_res[m] = 1;
		for (int k = 1; k <= o->n_sidebands; k++) {
			if (m + (size_t)k < nb)
				t->keep_reg[m + (size_t)k] = 1;
			if ((size_t)k < m)
				t->keep_reg[m - (size_t)k] = 1;
		}
	}
	*out = t;
	return 0;
}

void gw_tsa_free(struct gw_tsa *t)
{
	if (!t)
		return;
	if (t->fwd)
		fftw_destroy_plan(t->fwd);
	if (t->inv)
		fftw_destroy_plan(t->inv);
	fftw_free(t->in);
	fftw_free(t->out);
	fftw_free(t->spec);
	fftw_free(t->work);
	free(t->keep_reg);
	free(t->keep_res);
	free(t);
}

void gw_tsa_average(const float *x, size_t spr, size_t n_revs, double *avg)
{
	memset(avg, 0, spr * sizeof *avg);
	for (size_t r = 0; r < n_revs; r++)
		for (size_t i = 0; i < spr; i++)
			avg[i] += x[r * spr + i];
	for (size_t i = 0; i < spr; i++)
		avg[i] /= (double)(n_revs ? n_revs : 1);
}

/* out = inverse FFT of the bins where sel[i] == want (bin 0 always dropped). */
static void select_bins(struct gw_tsa *t, const unsigned char *sel, int want, double *dst)
{
	const size_t nb = t->o.spr / 2 + 1;

	for (size_t i = 0; i < nb; i++) {
		int on = i > 0 && sel[i] == want;

		t->work[i][0] = on ? t->spec[i][0] : 0;
		t->work[i][1] = on ? t->spec[i][1] : 0;
	}
	fftw_execute(t->inv);
	for (size_t i = 0; i < t->o.spr; i++)
		dst[i] = t->out[i] / (double)t->o.spr;
}

void gw_tsa_signals(struct gw_tsa *t, const double *avg, double *regular, double *residual,
		    double *difference, double *amp)
{
	const size_t nb = t->o.spr / 2 + 1;

	memcpy(t->in, avg, t->o.spr * sizeof *avg);
	fftw_execute(t->fwd);
	if (regular)
		select_bins(t, t->keep_reg, 1, regular);
	if (residual)
		select_bins(t, t->keep_res, 0, residual);
	if (difference)
		select_bins(t, t->keep_reg, 0, difference);
	if (amp)
		for (size_t i = 0; i < nb; i++)
			amp[i] = hypot(t->spec[i][0], t->spec[i][1]) / (double)t->o.spr *
				 (i == 0 || i == nb - 1 ? 1 : 2);
}

/* Add v with weight w at fractional position pos (revolutions) of an n-bin circular average,
 * split linearly between the two nearest bins. */
static void splat(double *sum, double *wsum, size_t n, double pos, double v, double w)
{
	double b = (pos - floor(pos)) * (double)n;
	size_t i = (size_t)b % n, k = (i + 1) % n;
	double f = b - floor(b);

	sum[i] += (1 - f) * w * v;
	wsum[i] += (1 - f) * w;
	sum[k] += f * w * v;
	wsum[k] += f * w;
}

int gw_tsa_planets(const float *x, size_t spr, size_t n_revs, const struct gw_tsa_planet_opts *o,
		   double *planet_avg, double *sun_avg, double *work)
{
	const int np = o->n_planets;
	const double win = o->window_rev > 0 ? o->window_rev : 1.0 / (np > 0 ? np : 1);
	const size_t m = o->spr_out;
	double *w_planet, *w_sun;

	if (np < 1 || o->zp < 1 || o->zs < 1 || o->zr < 1 || m < 4 || spr < 4 || !(win <= 1))
		return -EINVAL;
	w_planet = work;
	w_sun = work + (size_t)np * m;
	memset(work, 0, (size_t)(np + 1) * m * sizeof(double));
	if (planet_avg)
		memset(planet_avg, 0, (size_t)np * m * sizeof(double));
	if (sun_avg)
		memset(sun_avg, 0, m * sizeof(double));
	const double total = (double)(n_revs * spr);

	for (size_t r = 0; r <= n_revs; r++) {
		for (int p = 0; p < np; p++) {
			const double psi = (double)p / np;
			/* planet p sits psi ahead of planet 1 on the carrier, so it faces the
			 * sensor psi earlier: at carrier angle sensor_rev - psi (as in the model) */
			double centre = ((double)r + o->sensor_rev - psi) * (double)spr;
			long lo = (long)ceil(centre - 0.5 * win * (double)spr);
			long hi = (long)floor(centre + 0.5 * win * (double)spr);

			for (long i = lo; i <= hi; i++) {
				if (i < 0 || (double)i >= total)
					continue;
				double theta = (double)i / (double)spr;
				double u = ((double)i - centre) / (win * (double)spr);
				double w = 0.5 + 0.5 * cos(2 * M_PI * u);

				if (w <= 0)
					continue;
				if (planet_avg)
					splat(planet_avg + (size_t)p * m, w_planet + (size_t)p * m, m,
					      o->zr * (theta - psi) / o->zp, x[i], w);
				if (sun_avg)
					splat(sun_avg, w_sun, m, psi - o->zr * theta / o->zs, x[i], w);
			}
		}
	}
	for (size_t i = 0; planet_avg && i < (size_t)np * m; i++)
		planet_avg[i] = w_planet[i] > 0 ? planet_avg[i] / w_planet[i] : 0;
	for (size_t i = 0; sun_avg && i < m; i++)
		sun_avg[i] = w_sun[i] > 0 ? sun_avg[i] / w_sun[i] : 0;
	return 0;
}
