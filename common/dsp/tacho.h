/* Tachometer: pulse detection, pulse validation and a smooth shaft angle theta(t).
 *
 * Input is one of
 *   - an analog pulse channel (gw_tacho_push): a Schmitt trigger at threshold_v +/-
 *     hysteresis_v; the pulse time is where the rising edge crosses threshold_v, interpolated
 *     linearly between the two samples around it (sub-sample resolution);
 *   - external pulse timestamps (gw_tacho_push_pulses), e.g. from a CAN counter module;
 *   - external encoder angle samples (gw_tacho_push_angle), in tacho-shaft revolutions.
 * A pulse is accepted only when the next one confirms it. Its interval from the last
 * accepted pulse must be k predicted periods (linear extrapolation of the last two, so that
 * run-ups are followed; k = 1..4 within +/- tolerance), and the next pulse must be where the
 * candidate's own period and the change of the period from pulse to pulse put it, within the
 * confirmation tolerance: six times the RMS of the last confirmations' residuals (about 8
 * pulses; the tacho's jitter and the machine's changes of acceleration), at least 0.3 % of a
 * period, at most tolerance (tolerance / 2 at lock). A stray pulse a fraction d of a period
 * before a missing one makes the periods 1 - d and 1 + d: a residual of about 3 d, rejected
 * down to d = 0.1 %, where it bends the speed by no more (the candidate's change of period
 * from pulse to pulse is taken within 5 % of a period of the change before it, else a stray
 * a sixth of a period early reads as a deceleration that puts the next true pulse exactly
 * two periods later). Two exceptions keep a true change
 * of speed: a pulse within a third of that tolerance of the prediction is taken when the
 * next one is within tolerance (that one may be a stray, or the first after a change of
 * acceleration), and a pulse off the prediction is taken when a later waiting pulse is
 * within tolerance of it and the newest confirms that one tightly, so that the new speed
 * holds over two intervals (the start of a run-up at 300 rpm with one pulse a revolution
 * changes the period by 1.6 % a pulse). Of the pulses waiting, the best fit is taken (the
 * earliest when two later ones confirm it) and those before it are extra pulses, dropped
 * and counted, so a stray pulse close to the expected time is never taken for the real one;
 * the k - 1 missing pulses of an interval are filled in (periods changing evenly) and
 * counted. Tracking starts ("locks") on four pulses whose third period is what the first two
 * predict.
 *
 * The angle of the reference shaft (tacho-shaft revolutions times ratio) is a monotone
 * piecewise-cubic Hermite curve through the accepted pulses (Fritsch-Carlson slopes, as
 * MATLAB's pchip), so theta(t) and rpm(t) are smooth and never run backwards. A segment
 * is final once the pulse after its end is accepted: theta is available up to the
 * second-to-last accepted pulse (gw_tacho_known_until), three pulses behind the newest.
 *
 * Time is stream time in seconds: analog sample n is at n / rate_hz, counted over every
 * sample ever pushed (a gap does not rewind it). Streaming: the result does not depend on how
 * the input is split into blocks. No allocation after gw_tacho_new. */
#ifndef GW_TACHO_H
#define GW_TACHO_H

#include <stddef.h>
#include <stdint.h>

struct gw_tacho_opts {
	double rate_hz;          /* analog sample rate (unused for external input) */
	double threshold_v;      /* crossing level */
	double hysteresis_v;     /* half-width of the Schmitt band, >= 0 */
	int pulses_per_rev;      /* pulses per revolution of the tacho shaft */
	double ratio;            /* reference-shaft revolutions per tacho-shaft revolution */
	double tolerance;        /* accepted deviation from k predicted periods, fraction
				  * (default 0.2) */
	double timeout_s;        /* no pulse for this long: tracking is lost and restarts
				  * (default 2 s) */
};

/* Defaults: 2.5 V +/- 0.5 V, 1 pulse/rev, ratio 1, tolerance 0.2, timeout 2 s. */
void gw_tacho_opts_default(struct gw_tacho_opts *o);

struct gw_tacho_stats {
	uint64_t pulses;         /* pulses detected or received */
	uint64_t accepted;       /* pulses used for the angle (detected minus extra) */
	uint64_t missing;        /* pulses filled in */
	uint64_t extra;          /* pulses rejected */
	uint64_t resets;         /* tracking restarts (gap, timeout, gw_tacho_reset) */
};

struct gw_tacho;

/* -EINVAL for a non-positive rate, ratio or pulses_per_rev; -ENOMEM. */
int gw_tacho_new(const struct gw_tacho_opts *o, struct gw_tacho **out);
void gw_tacho_free(struct gw_tacho *t);

/* n analog samples, volts, stride floats apart (interleaved input). */
void gw_tacho_push(struct gw_tacho *t, const float *x, size_t n, size_t stride);

/* External pulse times (stream seconds, increasing; non-increasing ones count as extra). */
void gw_tacho_push_pulses(struct gw_tacho *t, const double *times_s, size_t n);

/* External encoder angle: tacho-shaft revolutions at t_s, unwrapped (non-decreasing). */
void gw_tacho_push_angle(struct gw_tacho *t, double t_s, double revs);

/* Tell the tacho that analog or external data has reached t_s even without a pulse (for the
 * timeout). gw_tacho_push does this itself. */
void gw_tacho_advance(struct gw_tacho *t, double t_s);

/* Forget the pulses (a data gap): the angle restarts at 0 with the next lock. */
void gw_tacho_reset(struct gw_tacho *t);

/* Reference-shaft angle is defined on [start, known_until]; both NaN while not locked.
 * The epoch counts resets, so that a consumer sees when theta restarted. */
double gw_tacho_known_from(const struct gw_tacho *t);
double gw_tacho_known_until(const struct gw_tacho *t);
uint64_t gw_tacho_epoch(const struct gw_tacho *t);

/* theta (reference revolutions since lock) and its rate (reference rev/s) at t_s.
 * -EAGAIN outside the known span. Queries may go in any order, monotone ones are O(1). */
int gw_tacho_angle(struct gw_tacho *t, double t_s, double *revs, double *rev_per_s);

/* The time at which theta reaches revs (the inverse; Newton on the cubic segment).
 * -EAGAIN outside the known span. */
int gw_tacho_time_at(struct gw_tacho *t, double revs, double *t_s, double *rev_per_s);

/* Drop pulses older than t_s (the consumer will not ask before it). */
void gw_tacho_release(struct gw_tacho *t, double t_s);

void gw_tacho_stats(const struct gw_tacho *t, struct gw_tacho_stats *s);

/* The back-th latest accepted pulse (0: the latest; filled ones included): its time and the
 * reference angle there, exact (the curve passes through it) and known one pulse behind the
 * newest, before the curve's end slope is: for a mean speed between two pulses. -EAGAIN
 * when there is no such pulse (not locked, or back beyond those kept). */
int gw_tacho_knot(const struct gw_tacho *t, uint64_t back, double *t_s, double *revs);

/* The time of the latest pulse received (accepted, waiting or extra) since the last reset;
 * NaN when none. */
double gw_tacho_last_pulse(const struct gw_tacho *t);

#endif
