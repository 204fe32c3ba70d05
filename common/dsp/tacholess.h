/* Tacholess speed tracking: the shaft angle from a gear-mesh line in the vibration, for when
 * the tacho is dead or absent.
 *
 * One accelerometer channel goes in (gw_tacholess_push, any unit). The tracked line is one
 * of the candidate orders of the options (input-shaft orders: on a ring-mounted sensor of a
 * planetary stage the strongest lines near the mesh are the carrier orders k N nearest to
 * Zr, not Zr itself), the one that is strongest when the tracker is seeded with a speed
 * (gw_tacholess_hint, the tacho's, or a nominal one).
 *
 * How (docs/theory.md §5, "Tacholess"):
 *   1. Heterodyne: x(t) e^{-j 2 pi psi(t)}, psi the phase of an oscillator at the line's
 *      predicted frequency, summed over D = round(rate / 800) samples (a boxcar decimator to
 *      about 800 Hz: its nulls at multiples of 800 Hz stop what would alias onto the line).
 *   2. Phase demodulation: three cascaded moving averages of L = 0.4 s (linear phase, an
 *      exact delay G = 3 (L - 1) / 2, -29 dB at the planet-pass distance of 890 rpm and
 *      -63 dB at the next line, 3 planet-pass orders away) leave the line alone at baseband;
 *      its phase unwrapped, plus the oscillator's phase G samples back, is the line's phase
 *      Phi(t - G / fd), in cycles. The oscillator only keeps the line inside the pass band:
 *      the phase it adds is taken out again, so its errors do not reach the angle.
 *   3. The oscillator is re-aimed every 10 ms at the measured frequency (the phase's slope
 *      over 0.1 s) extrapolated over the delay with the measured rate of change: the line
 *      stays within a fraction of a hertz of baseband through a run-up.
 *   4. A time-frequency ridge check every 80 ms: a 1024-point Hann FFT (1.28 s) of the
 *      baseband. Seeding picks the strongest candidate there; the line's power over the
 *      median of the +-40 Hz around it is the lock quality (snr_db, smoothed over about
 *      four frames; a seed needs 10 dB). Locked below 8 dB for half a second (about 2.5 s
 *      after the line went: the frame still holds it), the tracker is lost and seeks again
 *      at its last speed.
 * The input-shaft angle is Phi / order revolutions, pushed every 10 ms into a tacho in
 * encoder mode (tacho.h gw_tacho_push_angle), so that the order tracking takes it exactly
 * as it takes the tacho's (gw_tacholess_tacho). The angle lags the newest sample by G / fd
 * + about 10 ms, 0.61 s; it is smooth to about 1 Hz: faster speed changes are not followed.
 *
 * While a hint keeps coming (the tacho is good) the tracker runs free once locked and only
 * re-seeds when its speed is off the hints by more than 3 % for half a second. Time is stream time, samples
 * counted from the first push (a gap, gw_tacholess_reset, does not rewind it). No allocation
 * after gw_tacholess_new. */
#ifndef GW_TACHOLESS_H
#define GW_TACHOLESS_H

#include <stdbool.h>
#include <stddef.h>

#include "dsp/tacho.h"

#define GW_TACHOLESS_MAX_ORDERS 8

struct gw_tacholess_opts {
	double rate_hz;
	size_t n_orders;         /* candidate line orders, 1..GW_TACHOLESS_MAX_ORDERS */
	double orders[GW_TACHOLESS_MAX_ORDERS]; /* input-shaft orders */
	double ratio;            /* reference-shaft revolutions per input revolution (the
				  * angle curve's, as tacho.h's ratio) */
	double min_rpm;          /* input speeds it tracks; a lower one is lost */
};

struct gw_tacholess;

/* -EINVAL for a rate under 1600 Hz, no order, a non-positive order, ratio or min_rpm;
 * -ENOMEM. */
int gw_tacholess_new(const struct gw_tacholess_opts *o, struct gw_tacholess **out);
void gw_tacholess_free(struct gw_tacholess *t);

/* n samples of the channel, stride floats apart. */
void gw_tacholess_push(struct gw_tacholess *t, const float *x, size_t n, size_t stride);

/* The input speed now (at the latest sample pushed), rpm, known from elsewhere: seeds an
 * unlocked tracker, re-seeds a locked one that is off the hints by more than 3 % for half a
 * second. */
void gw_tacholess_hint(struct gw_tacholess *t, double rpm);

/* Without any hint (a tacho absent from the start): seek at rpm known within +-tol (a
 * fraction, under 0.2). The seed's frame is searched for the input speed at which all the
 * candidate lines stand highest together, so the rough speed need not tell the lines apart
 * (63 and 66 are 4.5 % apart: keep tol under that). Ignored while locked. */
void gw_tacholess_seed(struct gw_tacholess *t, double rpm, double tol);

/* A gap in the samples: lost, and the angle curve restarts (a new epoch of its tacho). */
void gw_tacholess_reset(struct gw_tacholess *t);

/* Locked on a line and giving angles. */
bool gw_tacholess_locked(const struct gw_tacholess *t);
/* Input rpm, the mean over the last 0.1 s of the angle curve (NaN when not locked; the
 * curve's own slope, gw_tacho_angle, is the speed at a point), the line's quality (dB, NaN
 * before the first ridge frame) and its order (NaN before a seed). */
double gw_tacholess_rpm(const struct gw_tacholess *t);
double gw_tacholess_snr_db(const struct gw_tacholess *t);
double gw_tacholess_order(const struct gw_tacholess *t);

/* The angle curve, for gw_cot_run and the tacho queries; owned by t. */
struct gw_tacho *gw_tacholess_tacho(struct gw_tacholess *t);

#endif
