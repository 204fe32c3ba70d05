/* Order spectrum: Hann-windowed FFT of angle-domain frames, scaled to peak amplitude.
 *
 * A frame of n samples covering R revolutions gives bins at orders i / R, i = 0..n/2.
 * Scaling: amp[i] = 2 |X_i| / sum(w) (amp[0] = |X_0| / sum(w)), so that a sine of peak
 * amplitude A at an order that falls on a bin reads A (MATLAB orderspectrum's amplitude
 * mode). Between bins gw_ospec_peak interpolates (Grandke's exact formula for the Hann
 * window: offset d = (2 a_{i+1} - a_i) / (a_i + a_{i+1}), amplitude a_i pi d (1 - d^2) /
 * sin(pi d)), recovering order and amplitude of an isolated line anywhere.
 * Averaging (gw_ospec_avg_*) is of power, so a steady line keeps its amplitude and noise
 * settles to its RMS level.
 * The envelope spectrum is that of |analytic signal| of the frame band-passed to
 * [lo_order, hi_order] (FFT-domain Hilbert), its mean removed, with the same scaling. */
#ifndef GW_OSPEC_H
#define GW_OSPEC_H

#include <stddef.h>

struct gw_ospec;

/* FFTW plans for frames of n samples (n >= 16). -EINVAL, -ENOMEM. Not thread-safe (FFTW
 * planning); the transforms themselves are. */
int gw_ospec_new(size_t n, struct gw_ospec **out);

/* Only the plans (and buffers) of what: planning costs more CPU at start-up than a minute of
 * spectra, so an ospec makes only those its caller uses. Calling a function it was not made
 * for is a programming error. */
enum {
	GW_OSPEC_AMPLITUDE = 1,   /* gw_ospec_amplitude, _amplitude_rect */
	GW_OSPEC_ENVELOPE = 2,    /* gw_ospec_envelope (and the amplitudes) */
	GW_OSPEC_POWER = 4,       /* gw_ospec_power */
	GW_OSPEC_ALL = 7
};
int gw_ospec_new_for(size_t n, unsigned what, struct gw_ospec **out);
void gw_ospec_free(struct gw_ospec *o);
size_t gw_ospec_bins(const struct gw_ospec *o); /* n / 2 + 1 */

/* amp: gw_ospec_bins() values. */
void gw_ospec_amplitude(struct gw_ospec *o, const float *x, double *amp);

/* The squares of gw_ospec_amplitude's (peak amplitude squared), without the square roots,
 * from a single-precision FFT (twice as fast; each bin within about 1e-6 of the frame's
 * strongest, a floor near -130 dB): for power averages such as the velocity frames'. */
void gw_ospec_power(struct gw_ospec *o, const float *x, double *pw);

/* The same without a window (amp[i] = 2 |X_i| / n). A line of a whole number of cycles per
 * frame falls on one bin and leaks into no other, so two such lines one bin apart read
 * exactly; any other line leaks far (sinc sidelobes, -13 dB and falling as 1 / distance),
 * and is not read here (gw_ospec_peak's interpolation is for the Hann spectrum). For
 * synchronous lines of an order-tracked frame of whole revolutions (sideband families). */
void gw_ospec_amplitude_rect(struct gw_ospec *o, const float *x, double *amp);

/* Envelope order spectrum; orders in units of the frame's bins per order (bins_per_order =
 * R, the revolutions in the frame). */
void gw_ospec_envelope(struct gw_ospec *o, const float *x, double bins_per_order,
		       double lo_order, double hi_order, double *amp);

/* Strongest interpolated line within +/- halfwidth orders of order (bin spacing 1 /
 * bins_per_order). *peak_order and *peak_amp; 0, or -ERANGE if the search leaves the
 * spectrum. */
int gw_ospec_peak(const double *amp, size_t n_bins, double bins_per_order, double order,
		  double halfwidth, double *peak_order, double *peak_amp);

/* The k strongest local maxima (interpolated), strongest first; returns how many (<= k).
 * Lines below min_order are skipped. */
size_t gw_ospec_top_lines(const double *amp, size_t n_bins, double bins_per_order,
			  double min_order, size_t k, double *orders, double *amps);

/* Power average of amplitude spectra. */
struct gw_ospec_avg {
	double *power;      /* caller-provided, n_bins doubles */
	size_t n_bins;
	size_t count;
};
void gw_ospec_avg_init(struct gw_ospec_avg *a, double *power, size_t n_bins);
void gw_ospec_avg_add(struct gw_ospec_avg *a, const double *amp);
void gw_ospec_avg_get(const struct gw_ospec_avg *a, double *amp);

#endif
