#include "ospec.h"

#include <errno.h>
#include <fftw3.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

struct gw_ospec {
	size_t n;
	double *win, win_sum, winf_sum;
	double *in;
	fftw_complex *spec;
	fftw_plan fwd;
	/* envelope: complex band-passed spectrum -> analytic signal */
	fftw_complex *zin, *zout;
	fftw_plan inv;
	double *env;
	/* gw_ospec_power in single precision */
	float *winf, *inf;
	fftwf_complex *specf;
	fftwf_plan fwdf;
};

int gw_ospec_new_for(size_t n, unsigned what, struct gw_ospec **out)
{
	struct gw_ospec *o;
	const bool dbl = what & (GW_OSPEC_AMPLITUDE | GW_OSPEC_ENVELOPE);
	const bool env = what & GW_OSPEC_ENVELOPE, pw = what & GW_OSPEC_POWER;

	if (n < 16 || !what || (what & ~(unsigned)GW_OSPEC_ALL))
		return -EINVAL;
	o = calloc(1, sizeof *o);
	if (!o)
		return -ENOMEM;
	o->n = n;
	o->win = fftw_alloc_real(n);
	if (!o->win)
		goto nomem;
	if (dbl) {
		o->in = fftw_alloc_real(n);
		o->spec = fftw_alloc_complex(n / 2 + 1);
		if (!o->in || !o->spec)
			goto nomem;
		o->fwd = fftw_plan_dft_r2c_1d((int)n, o->in, o->spec, FFTW_ESTIMATE);
		if (!o->fwd)
			goto nomem;
	}
	if (env) {
		o->env = fftw_alloc_real(n);
		o->zin = fftw_alloc_complex(n);
		o->zout = fftw_alloc_complex(n);
		if (!o->env || !o->zin || !o->zout)
			goto nomem;
		o->inv = fftw_plan_dft_1d((int)n, o->zin, o->zout, FFTW_BACKWARD, FFTW_ESTIMATE);
		if (!o->inv)
			goto nomem;
	}
	if (pw) {
		o->winf = fftwf_alloc_real(n);
		o->inf = fftwf_alloc_real(n);
		o->specf = fftwf_alloc_complex(n / 2 + 1);
		if (!o->winf || !o->inf || !o->specf)
			goto nomem;
		o->fwdf = fftwf_plan_dft_r2c_1d((int)n, o->inf, o->specf, FFTW_ESTIMATE);
		if (!o->fwdf)
			goto nomem;
	}
	/* periodic Hann: exact for frames of whole revolutions */
	o->win_sum = 0;
	o->winf_sum = 0;
	for (size_t i = 0; i < n; i++) {
		o->win[i] = 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)n);
		o->win_sum += o->win[i];
		if (pw) {
			o->winf[i] = (float)o->win[i];
			o->winf_sum += o->winf[i];
		}
	}
	*out = o;
	return 0;
nomem:
	gw_ospec_free(o);
	return -ENOMEM;
}

int gw_ospec_new(size_t n, struct gw_ospec **out)
{
	return gw_ospec_new_for(n, GW_OSPEC_ALL, out);
}

void gw_ospec_free(struct gw_ospec *o)
{
	if (!o)
		return;
	if (o->fwd)
		fftw_destroy_plan(o->fwd);
	if (o->inv)
		fftw_destroy_plan(o->inv);
	if (o->fwdf)
		fftwf_destroy_plan(o->fwdf);
	fftwf_free(o->winf);
	fftwf_free(o->inf);
	fftwf_free(o->specf);
	fftw_free(o->win);
	fftw_free(o->in);
	fftw_free(o->env);
	fftw_free(o->spec);
	fftw_free(o->zin);
	fftw_free(o->zout);
	free(o);
}

size_t gw_ospec_bins(const struct gw_ospec *o)
{
	return o->n / 2 + 1;
}

/* The end bins (0, and n/2 for even n) are not doubled: out of the loop, so that the loop
 * is a plain map the compiler vectorises (sqrt is one instruction: -fno-math-errno). */
static void amp_from_spec(const struct gw_ospec *o, double win_sum, double *restrict amp)
{
	const size_t nb = o->n / 2 + 1;
	const double *restrict sp = &o->spec[0][0];

	for (size_t i = 0; i < nb; i++)
		amp[i] = 2 * (sqrt(sp[2 * i] * sp[2 * i] + sp[2 * i + 1] * sp[2 * i + 1]) / win_sum);
	amp[0] /= 2;
	if (o->n % 2 == 0)
		amp[nb - 1] /= 2;
}

void gw_ospec_amplitude(struct gw_ospec *o, const float *x, double *amp)
{
	for (size_t i = 0; i < o->n; i++)
		o->in[i] = o->win[i] * x[i];
	fftw_execute(o->fwd);
	amp_from_spec(o, o->win_sum, amp);
}

void gw_ospec_power(struct gw_ospec *o, const float *restrict x, double *restrict pw)
{
	const size_t nb = o->n / 2 + 1;
	const double k = 2 / o->winf_sum, k2 = k * k;
	const float *restrict w = o->winf, *restrict sp = &o->specf[0][0];
	float *restrict in = o->inf;

	for (size_t i = 0; i < o->n; i++)
		in[i] = w[i] * x[i];
	fftwf_execute(o->fwdf);
	for (size_t i = 0; i < nb; i++) {
		const double re = sp[2 * i], im = sp[2 * i + 1];

		pw[i] = (re * re + im * im) * k2;
	}
	pw[0] /= 4;
	if (o->n % 2 == 0)
		pw[nb - 1] /= 4;
}

void gw_ospec_amplitude_rect(struct gw_ospec *o, const float *x, double *amp)
{
	for (size_t i = 0; i < o->n; i++)
		o->in[i] = x[i];
	fftw_execute(o->fwd);
	amp_from_spec(o, (double)o->n, amp);
}

void gw_ospec_envelope(struct gw_ospec *o, const float *x, double bins_per_order,
		       double lo_order, double hi_order, double *amp)
{
	const size_t nb = o->n / 2 + 1;
	double mean = 0;

	/* Band-pass and Hilbert in one: keep the positive-frequency bins of the band, doubled. */
	for (size_t i = 0; i < o->n; i++)
		o->in[i] = x[i];
	fftw_execute(o->fwd);
	memset(o->zin, 0, o->n * sizeof *o->zin);
	for (size_t i = 1; i < nb; i++) {
		double ord = (double)i / bins_per_order;

		if (ord >= lo_order && ord <= hi_order) {
			o->zin[i][0] = 2 * o->spec[i][0];
			o->zin[i][1] = 2 * o->spec[i][1];
		}
	}
	fftw_execute(o->inv);
	/* the magnitude as sqrt(re^2 + im^2), a vector square root, where hypot is a libm call
	 * per sample guarding against overflows that volts cannot reach (within an ulp of it) */
	const double *restrict zo = &o->zout[0][0];
	double *restrict env = o->env;
	const double n = (double)o->n;

	for (size_t i = 0; i < o->n; i++)
		env[i] = sqrt(zo[2 * i] * zo[2 * i] + zo[2 * i + 1] * zo[2 * i + 1]) / n;
	for (size_t i = 0; i < o->n; i++)
		mean += env[i];
	mean /= (double)o->n;
	for (size_t i = 0; i < o->n; i++)
		o->in[i] = o->win[i] * (o->env[i] - mean);
	fftw_execute(o->fwd);
	amp_from_spec(o, o->win_sum, amp);
}

/* Grandke: for a Hann window the two bins around a line fix its offset and amplitude. */
static void interpolate(const double *amp, size_t n_bins, size_t i, double *pos, double *a)
{
	double b = amp[i], l = i > 0 ? amp[i - 1] : 0, r = i + 1 < n_bins ? amp[i + 1] : 0;
	double d;

	if (b <= 0) {
		*pos = (double)i;
		*a = 0;
		return;
	}
	d = r > l ? (2 * r - b) / (b + r) : -(2 * l - b) / (b + l);
	if (d > 0.5)
		d = 0.5;
	if (d < -0.5)
		d = -0.5;
	*pos = (double)i + d;
	*a = fabs(d) < 1e-9 ? b : b * M_PI * d * (1 - d * d) / sin(M_PI * d);
}

int gw_ospec_peak(const double *amp, size_t n_bins, double bins_per_order, double order,
		  double halfwidth, double *peak_order, double *peak_amp)
{
	double lo = (order - halfwidth) * bins_per_order, hi = (order + halfwidth) * bins_per_order;
	long a = (long)floor(lo), b = (long)ceil(hi);

	if (a < 0)
		a = 0;
	if (b >= (long)n_bins)
		b = (long)n_bins - 1;
	if (a > b)
		return -ERANGE;
	long best = a;

	for (long i = a; i <= b; i++)
		if (amp[i] > amp[best])
			best = i;
	double pos, v;

	interpolate(amp, n_bins, (size_t)best, &pos, &v);
	*peak_order = pos / bins_per_order;
	*peak_amp = v;
	return 0;
}

size_t gw_ospec_top_lines(const double *amp, size_t n_bins, double bins_per_order,
			  double min_order, size_t k, double *orders, double *amps)
{
	size_t got = 0;

	for (size_t i = 1; i + 1 < n_bins; i++) {
		if ((double)i / bins_per_order < min_order || amp[i] <= amp[i - 1] ||
		    amp[i] < amp[i + 1])
			continue;
		double pos, v;

		interpolate(amp, n_bins, i, &pos, &v);
		/* insertion into the sorted list */
		size_t j = got < k ? got++ : k;

		if (j == k && (k == 0 || v <= amps[k - 1]))
			continue;
		if (j == k)
			j = k - 1;
		while (j > 0 && amps[j - 1] < v) {
			amps[j] = amps[j - 1];
			orders[j] = orders[j - 1];
			j--;
		}
		amps[j] = v;
		orders[j] = pos / bins_per_order;
	}
	return got;
}

void gw_ospec_avg_init(struct gw_ospec_avg *a, double *power, size_t n_bins)
{
	a->power = power;
	a->n_bins = n_bins;
	a->count = 0;
	memset(power, 0, n_bins * sizeof *power);
}

void gw_ospec_avg_add(struct gw_ospec_avg *a, const double *amp)
{
	for (size_t i = 0; i < a->n_bins; i++)
		a->power[i] += amp[i] * amp[i];
	a->count++;
}

void gw_ospec_avg_get(const struct gw_ospec_avg *a, double *amp)
{
	for (size_t i = 0; i < a->n_bins; i++)
		amp[i] = a->count ? sqrt(a->power[i] / (double)a->count) : 0;
}
