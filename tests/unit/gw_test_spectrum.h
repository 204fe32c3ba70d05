/* Order spectrum of a steady simulated run, shared by the model tests and the sideband
 * benchmark (tests/bench/bench_sidebands.c): FFTW over exactly R carrier revolutions sampled
 * at an integer number of samples per revolution, so that every line at a multiple of 1/R
 * carrier order sits on a bin. The steady model response is then exactly periodic over the
 * 48-revolution hunting period, so no window is used: a Hann window would leak each line
 * into its neighbours 1/R away, which are lines of the other family.
 * Family-only lines (docs/theory.md §3) of the rig's 16/24/65 teeth, carrier orders o:
 *   planet fault  o * Zp integer, o * 8 not (the comb k Zr/Zp, k = 1, 2, 4, 5, ...)
 *   sun fault     o * Zs integer, o * 8 not (k Zr/Zs with k odd)
 * (2 Zr/Zs and 3 Zr/Zp differ by an integer: multiples of 1/8 belong to both). */
#ifndef GW_TEST_SPECTRUM_H
#define GW_TEST_SPECTRUM_H

#include <complex.h>
#include <fftw3.h>
#include <math.h>
#include <stdlib.h>

struct gw_order_spectrum {
	size_t n_bins;
	double revs;       /* carrier revolutions analysed (= bins per order) */
	double *amp;       /* single-sided amplitude per bin, signal units */
};

/* x: n samples covering `revs` carrier revolutions. 0 or -1 (allocation). */
static inline int gw_order_spectrum_compute(const double *x, size_t n, double revs,
					    struct gw_order_spectrum *s)
{
	double *in = fftw_alloc_real(n);
	fftw_complex *out = fftw_alloc_complex(n / 2 + 1);
	double wsum = 0;

	s->amp = malloc((n / 2 + 1) * sizeof *s->amp);
	if (!in || !out || !s->amp) {
		fftw_free(in);
		fftw_free(out);
		free(s->amp);
		s->amp = NULL;  /* cmocka's assert returns to the caller's reads: never a freed pointer */
		s->n_bins = 0;
		return -1;
	}
	for (size_t i = 0; i < n; i++) {
		in[i] = x[i];
		wsum += 1.0;
	}
	fftw_plan p = fftw_plan_dft_r2c_1d((int)n, in, out, FFTW_ESTIMATE);

	fftw_execute(p);
	fftw_destroy_plan(p);
	s->n_bins = n / 2 + 1;
	s->revs = revs;
	for (size_t k = 0; k < s->n_bins; k++)
		s->amp[k] = 2.0 * cabs(out[k]) / wsum;
	fftw_free(in);
	fftw_free(out);
	return 0;
}

static inline void gw_order_spectrum_free(struct gw_order_spectrum *s)
{
	free(s->amp);
	s->amp = NULL;
}

/* Amplitude of the line at carrier order o (the nearest bin). */
static inline double gw_order_amp(const struct gw_order_spectrum *s, double o)
{
	const long k = lround(o * s->revs);

	return k >= 0 && (size_t)k < s->n_bins ? s->amp[k] : 0.0;
}

enum gw_test_comb { GW_TEST_COMB_PLANET, GW_TEST_COMB_SUN, GW_TEST_COMB_OTHER };

/* Which family a line at order k / 48 belongs to alone (needs revs a multiple of 48). */
static inline enum gw_test_comb gw_test_comb_of48(long k48)
{
	if (k48 % 6 == 0)
		return GW_TEST_COMB_OTHER;  /* multiples of 1/8: integer, shared or both */
	if (k48 % 2 == 0)
		return GW_TEST_COMB_PLANET; /* multiple of 1/24 */
	if (k48 % 3 == 0)
		return GW_TEST_COMB_SUN;    /* multiple of 1/16 */
	return GW_TEST_COMB_OTHER;
}

/* Strongest family-only line in [o_lo, o_hi] carrier orders, and the family's total power,
 * both in dB re `ref`. Lines the resolution 1 / revs cannot place on a bin are skipped: with
 * revs = 24 the planet family is complete, with 16 the sun family. */
static inline void gw_test_comb_level(const struct gw_order_spectrum *s, enum gw_test_comb fam,
				   double o_lo, double o_hi, double ref, double *max_db,
				   double *sum_db)
{
	double mx = 0, pw = 0;

	for (long k = lround(o_lo * 48); k <= lround(o_hi * 48); k++) {
		if (gw_test_comb_of48(k) != fam || (k * (long)lround(s->revs)) % 48 != 0)
			continue;
		const double a = gw_order_amp(s, k / 48.0);

		pw += a * a;
		if (a > mx)
			mx = a;
	}
	*max_db = 20.0 * log10(mx / ref + 1e-300);
	*sum_db = 10.0 * log10(pw / (ref * ref) + 1e-300);
}

#endif
