/* Computed order tracking: time samples -> samples at uniform angle steps of a shaft.
 *
 * The history of every channel is kept in rings (deinterleaved floats) at the input rate and,
 * through a cascade of half-band low-pass decimators (23-tap Kaiser windowed sinc, flat within
 * 0.002 dB to 0.155 fs and > 70 dB down from 0.345 fs), at 1/2, 1/4 ... 1/256 of it. Angle sample k sits at
 * theta_k = theta_lock + k / samples_per_rev reference revolutions; its time t_k comes from the
 * tacho curve (gw_tacho_time_at). Its value is a windowed-sinc band-limited interpolation
 * (Kaiser, 10 zero crossings each side, tabulated at 512 points per crossing and linearly
 * interpolated: Smith's bandlimited interpolation) of the samples around t_k, with a cutoff
 * that follows the current speed: cutoff_hz = cutoff_order * f_ref(t_k). The interpolation
 * reads the coarsest level on which that cutoff is still below 0.8 of the level's Nyquist, so
 * the kernel always spans about 25-50 samples whatever the speed. The kernel is thus at once
 * the anti-alias low-pass matched to the highest analysed order at the current speed and the
 * interpolator. cutoff_order defaults to samples_per_rev / 2: orders up to max_order pass
 * flat, and everything that could fold back below max_order in the angle domain (above
 * samples_per_rev - max_order) is stopped; max_order <= 0.4 samples_per_rev keeps the
 * transition band wide enough for > 60 dB.
 *
 * Streaming: angle samples are produced as soon as their time is covered by the tacho and
 * by the half-width of the kernel; the output does not depend on the input block sizes.
 * When the tacho restarts (gap, timeout) the tracker restarts at k = 0 (gw_cot_epoch changes):
 * samples are never interpolated across a gap. No allocation after gw_cot_new. */
#ifndef GW_COT_H
#define GW_COT_H

#include <stddef.h>
#include <stdint.h>

#include "dsp/tacho.h"

/* The half-band low-pass of the cascade (23 taps, Kaiser beta 7 windowed sinc; the flatness
 * and stop band above), for other decimators of the same signals (levels.h): hb[0] the centre
 * tap 0.5, hb[i] tap i either side, zero for even i. */
#define GW_COT_HALFBAND_H 11
void gw_cot_halfband(float hb[GW_COT_HALFBAND_H + 1]);

struct gw_cot_opts {
	double rate_hz;
	size_t n_channels;        /* tracked channels */
	int samples_per_rev;      /* of the reference shaft, a power of two */
	double max_order;         /* highest analysed order; < samples_per_rev / 2 */
	double cutoff_order;      /* anti-alias cutoff order; 0: samples_per_rev / 2 */
	double history_s;         /* ring length in seconds; 0: 4 s. Bounds the lowest speed:
				   * the kernel half-width and the tacho latency must fit. */
};

struct gw_cot;

/* -EINVAL (samples_per_rev not a power of two, max_order above 0.45 samples_per_rev ...),
 * -ENOMEM. */
int gw_cot_new(const struct gw_cot_opts *o, struct gw_cot **out);
void gw_cot_free(struct gw_cot *c);

/* Append frames of input: channel i of the tracker is column map[i] of the interleaved
 * rows of stride floats. */
void gw_cot_push(struct gw_cot *c, const float *x, size_t frames, size_t stride,
		 const int *map);

/* Time samples pushed so far (index of the next one). */
uint64_t gw_cot_pushed(const struct gw_cot *c);

/* One angle sample. */
struct gw_cot_sample {
	uint64_t k;               /* index since the tracker's epoch started */
	double t_s;               /* its time */
	double rev_per_s;         /* reference speed there */
	uint64_t consumed;        /* every time sample below this index is before t_s */
};

/* Produce up to max angle samples into y (n_channels floats each, interleaved) and their
 * descriptions into s (may be NULL). Returns how many. A tacho restart since the last call
 * restarts k at 0 before anything is produced (see gw_cot_epoch). */
size_t gw_cot_run(struct gw_cot *c, struct gw_tacho *t, float *y, struct gw_cot_sample *s,
		  size_t max);

uint64_t gw_cot_epoch(const struct gw_cot *c);

/* Restarts because the tacho's latency outgrew the history (speed too low for history_s). */
uint64_t gw_cot_overruns(const struct gw_cot *c);

/* Contiguous view of channel ch's time samples [from, to) if they are still in the ring
 * (NULL otherwise). */
const float *gw_cot_history(const struct gw_cot *c, size_t ch, uint64_t from, uint64_t to);

/* Restart at k = 0 with the next run, keeping the history: the caller changed the tacho it
 * runs with (another source of the same shaft's angle). */
void gw_cot_restart(struct gw_cot *c);

/* Forget the history and restart (data gap). */
void gw_cot_reset(struct gw_cot *c);

/* Fixed-ratio band-limited resampling of an angle-domain signal (used to average over a shaft
 * that is not the reference): y[i] = x at position start + i * step (in samples of x), for
 * i < m, with the same kernel and a cutoff at 0.9 * min(1, 1 / step) of x's Nyquist.
 * Positions whose kernel runs off x read x as zero there; callers keep a margin. */
void gw_cot_resample_fixed(const float *x, size_t n, double start, double step, float *y,
			   size_t m);

#endif
