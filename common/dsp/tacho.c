#include "tacho.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/* Knots kept for the angle curve; old ones are released by the consumer, and when it does not
 * the oldest are overwritten (it is then too late for them anyway). */
#define KNOTS 8192
#define KMASK (KNOTS - 1)
#define MAX_FILL 4          /* more than 3 missing pulses in a row: tracking is lost */
#define CANDS 8             /* pulses waiting for confirmation; one more: relock */
#define LOCK_PULSES 4
/* The confirmation tolerance never goes below this (fraction of a period): a stray pulse
 * closer than a third of it to a missing one is taken for it and bends the speed by about
 * as much; a change of acceleration makes the next pulse miss the prediction by more. */
#define TIGHT_MIN 0.003
#define MAX_JERK 0.05       /* change of the period's change per pulse, fraction of a period */
#define RES_WEIGHT 8.0      /* pulses over which the confirmation residuals are averaged */

struct gw_tacho {
	struct gw_tacho_opts o;
	double rev_per_pulse;    /* reference revolutions per pulse */
	/* analog detector */
	uint64_t n;              /* samples pushed */
	float prev;
	bool high;               /* Schmitt state; starts high so that a stream starting inside a
				  * pulse does not emit half a pulse */
	bool have_cand;
	double cand;             /* latest upward threshold crossing, in samples */
	/* validation */
	bool locked;
	double pre[LOCK_PULSES];
	int npre;
	double t_last, period, period_prev;
	long period_k;           /* pulses the latest period was measured over */
	double res2;             /* mean square confirmation residual, per period */
	/* received since t_last, oldest first: a pulse is accepted once a later one confirms
	 * its period, so that a stray pulse close to the expected time is never taken for it */
	double wait[CANDS];
	int nwait;
	double last_time_s;      /* latest time seen, for the timeout */
	double last_pulse_s;     /* latest pulse received since the reset, NaN: none */
	/* the curve: knots [tail, head) */
	double kt[KNOTS], kth[KNOTS], km[KNOTS];
	uint64_t head, tail, cursor;
	uint64_t epoch;
	struct gw_tacho_stats st;
};

void gw_tacho_opts_default(struct gw_tacho_opts *o)
{
	*o = (struct gw_tacho_opts){ .rate_hz = 51200, .threshold_v = 2.5, .hysteresis_v = 0.5,
				     .pulses_per_rev = 1, .ratio = 1, .tolerance = 0.2,
				     .timeout_s = 2 };
}

int gw_tacho_new(const struct gw_tacho_opts *o, struct gw_tacho **out)
{
	struct gw_tacho *t;

	if (!(o->rate_hz > 0) || !(o->ratio > 0) || o->pulses_per_rev < 1 ||
	    !(o->hysteresis_v >= 0) || !(o->tolerance > 0 && o->tolerance < 0.5) ||
	    !(o->timeout_s > 0))
		return -EINVAL;
	t = calloc(1, sizeof *t);
	if (!t)
		return -ENOMEM;
	t->o = *o;
	t->rev_per_pulse = o->ratio / o->pulses_per_rev;
	t->high = true;
	t->last_pulse_s = NAN;
	*out = t;
	return 0;
}

void gw_tacho_free(struct gw_tacho *t)
{
	free(t);
}

void gw_tacho_reset(struct gw_tacho *t)
{
	if (t->locked || t->npre)
		t->st.resets++;
	t->locked = false;
	t->npre = 0;
	t->nwait = 0;
	t->last_pulse_s = NAN;
	t->head = t->tail = t->cursor = 0;
	t->epoch++;
}

/* Fritsch-Carlson slope at knot i from its neighbours (pchip's interior formula). */
static double interior_slope(const struct gw_tacho *t, uint64_t i)
{
	double h0 = t->kt[(i)&KMASK] - t->kt[(i - 1) & KMASK];
	double h1 = t->kt[(i + 1) & KMASK] - t->kt[i & KMASK];
	double d0 = (t->kth[i & KMASK] - t->kth[(i - 1) & KMASK]) / h0;
	double d1 = (t->kth[(i + 1) & KMASK] - t->kth[i & KMASK]) / h1;

	if (d0 * d1 <= 0)
		return 0;
	double w1 = 2 * h1 + h0, w2 = h1 + 2 * h0;

	return (w1 + w2) / (w1 / d0 + w2 / d1);
}

static void add_knot(struct gw_tacho *t, double time_s, double theta)
{
	uint64_t i = t->head;

	if (t->head - t->tail == KNOTS) {
		t->tail++;
		if (t->cursor < t->tail)
			t->cursor = t->tail;
	}
	t->kt[i & KMASK] = time_s;
	t->kth[i & KMASK] = theta;
	t->km[i & KMASK] = 0;
	t->head++;
	/* A knot finalises its predecessor's slope. */
	if (i >= 2)
		t->km[(i - 1) & KMASK] = interior_slope(t, i - 1);
	if (i == 2) {
		/* pchip's one-sided end slope, shape-preserving */
		double h0 = t->kt[1] - t->kt[0], h1 = t->kt[2] - t->kt[1];
		double d0 = (t->kth[1] - t->kth[0]) / h0, d1 = (t->kth[2] - t->kth[1]) / h1;
		double m = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);

		if (m * d0 <= 0)
			m = 0;
		else if (d0 * d1 <= 0 && fabs(m) > 3 * fabs(d0))
			m = 3 * d0;
		t->km[0] = m;
	}
}

static void accept(struct gw_tacho *t, double tp)
{
	double theta = t->head ? t->kth[(t->head - 1) & KMASK] + t->rev_per_pulse : 0;

	add_knot(t, tp, theta);
	t->st.accepted++;
}

/* Four pulses in a row whose third period is what the first two predict (within tolerance,
 * so a run-up locks, and a stray or missing pulse among them does not). */
static void try_lock(struct gw_tacho *t, double tp)
{
	t->pre[t->npre++] = tp;
	if (t->npre < LOCK_PULSES)
		return;
	const double a = t->pre[1] - t->pre[0], b = t->pre[2] - t->pre[1], c = t->pre[3] - t->pre[2];

	if (a > 0 && b > 0 && c > 0 && b / a < 1.5 && a / b < 1.5 &&
	    fabs(c - (2 * b - a)) <= t->o.tolerance * b) {
		t->locked = true;
		t->head = t->tail = t->cursor = 0;
		for (int i = 0; i < LOCK_PULSES; i++)
			accept(t, t->pre[i]);
		t->period_prev = b;
		t->period = c;
		t->period_k = 1;
		/* the tolerance starts wide and narrows as the tacho shows its jitter */
		t->res2 = (t->o.tolerance / 12) * (t->o.tolerance / 12);
		t->t_last = t->pre[3];
		t->npre = 0;
		t->nwait = 0;
		return;
	}
	memmove(t->pre, t->pre + 1, (LOCK_PULSES - 1) * sizeof t->pre[0]);
	t->npre = LOCK_PULSES - 1;
}

/* How well dt fits a whole number k (1..MAX_FILL) of periods: |dt / period - k|, or a
 * value above the tolerance when it fits none. */
static double fit(double dt, double period, long *k)
{
	const double r = dt / period;

	*k = lround(r);
	if (*k < 1 || *k > MAX_FILL)
		return 1;
	return fabs(r - (double)*k);
}

/* Tracking is lost: the pulses still waiting (and tp) are the next lock's. */
static void relock(struct gw_tacho *t, double tp)
{
	double c[CANDS];
	const int n = t->nwait;

	memcpy(c, t->wait, (size_t)n * sizeof c[0]);
	gw_tacho_reset(t);
	t->last_pulse_s = tp;
	for (int i = 0; i < n; i++)
		try_lock(t, c[i]);
	try_lock(t, tp);
}

/* Where the pulse dt2 after a candidate falls in the candidate's own periods: pc its period
 * (the mean over its k1 pulses from the last accepted one), d the change of the period from
 * pulse to pulse. |dt2 - predicted| per period and pulse, k2 the pulses it spans; above any
 * tolerance when it spans none or too many. */
static double confirm(double pc, double d, long k1, double dt2, long *k2)
{
	const double next = pc + d * (double)(k1 + 1) / 2; /* the period right after it */

	*k2 = 0;
	if (!(next > 0.5 * pc))
		return 1;
	*k2 = lround(dt2 / next);
	if (*k2 < 1 || *k2 > MAX_FILL)
		return 1;
	const double q = (double)*k2;

	return fabs(dt2 - (q * next + d * q * (q - 1) / 2)) / (pc * q);
}

/* The period change per pulse between a period p0 over k0 pulses and p1 over k1 after it
 * (their midpoints are (k0 + k1) / 2 pulses apart), within MAX_JERK of p1 of the change
 * before, d0: a stray pulse a sixth of a period before a missing one would otherwise read as
 * a deceleration that puts the next true pulse exactly two of its periods later. */
static double period_step(double p0, long k0, double p1, long k1, double d0)
{
	const double d = (p1 - p0) / ((double)(k0 + k1) / 2), m = MAX_JERK * p1;

	return d < d0 - m ? d0 - m : d > d0 + m ? d0 + m : d;
}

/* The confirmation tolerance: six times the RMS of the confirmed pulses' residuals (the
 * tacho's own jitter and the machine's changes of acceleration), between TIGHT_MIN and the
 * configured tolerance. */
static double tight_tol(const struct gw_tacho *t)
{
	const double v = 6 * sqrt(t->res2);

	return v < TIGHT_MIN ? TIGHT_MIN : v > t->o.tolerance ? t->o.tolerance : v;
}

/* The waiting pulse that tp confirms best, -1 if none: its interval from the last accepted
 * pulse k1 predicted periods within the tolerance, and tp where its own period and the trend
 * put the next pulses within the tight tolerance. With two_step, a candidate whose period is
 * new (a change of acceleration the prediction could not know) is taken when a waiting pulse
 * after it is within the tolerance and tp confirms that one's period tightly: the new speed
 * then holds over two intervals, which a stray pulse does not give. */
static int choose(const struct gw_tacho *t, double tp, bool two_step, long *k_out, double *res_out)
{
	double pred = t->period + (t->period - t->period_prev);
	const double tol = t->o.tolerance, tight = tight_tol(t);
	const double d0 = (t->period - t->period_prev) / (double)t->period_k;
	int best = -1;
	double best_res = INFINITY;

	if (pred < 0.5 * t->period)
		pred = 0.5 * t->period;
	else if (pred > 1.5 * t->period)
		pred = 1.5 * t->period;
	for (int i = 0; i < t->nwait; i++) {
		long k1, k2 = 0, k3 = 0;
		const double c = t->wait[i], r1 = fit(c - t->t_last, pred, &k1);

		if (r1 > tol)
			continue;
		const double pc = (c - t->t_last) / (double)k1;
		const double d = period_step(t->period, t->period_k, pc, k1, d0);

		if (!two_step) {
			const double r2 = confirm(pc, d, k1, tp - c, &k2);

			if ((r2 <= tight || (r1 <= tight / 3 && r2 <= tol)) && r1 + r2 < best_res) {
				best = i;
				*k_out = k1;
				/* where the next pulse is not as predicted, it may be a stray one:
				 * it says nothing of the tacho's jitter */
				*res_out = r2 <= tight ? r2 : r1;
				best_res = r1 + r2;
			}
			continue;
		}
		for (int j = i + 1; j < t->nwait; j++) {
			const double w = t->wait[j], r2 = confirm(pc, d, k1, w - c, &k2);

			if (r2 > tol)
				continue;
			const double pw = (w - c) / (double)k2;
			const double r3 = confirm(pw, period_step(pc, k1, pw, k2, d), k2, tp - w, &k3);

			if (r3 <= tight && r1 + r2 + r3 < best_res) {
				best = i;
				*k_out = k1;
				*res_out = r2;
				best_res = r1 + r2 + r3;
			}
		}
	}
	return best;
}

/* Accept waiting pulse i, k pulses after the last accepted one; res its confirmation
 * residual. */
static void take(struct gw_tacho *t, int i, long k, double res)
{
	const double c = t->wait[i], dt = c - t->t_last;

	t->st.extra += (uint64_t)i; /* the ones before it */
	/* missing pulses in between: the periods grow or shrink evenly from the last one so
	 * that they add up to dt (a run-up's pulses are not evenly spaced) */
	const double p0 = t->period, kd = (double)k;
	const double step = 2 * (dt - kd * p0) / (kd * (kd + 1));

	for (long q = 1; q < k; q++) {
		accept(t, t->t_last + (double)q * p0 + step * (double)(q * (q + 1)) / 2);
		t->st.missing++;
		t->st.accepted--; /* filled, not received */
	}
	accept(t, c);
	t->period_prev = t->period;
	t->period = dt / kd;
	t->period_k = k;
	t->t_last = c;
	t->res2 += (res * res - t->res2) / RES_WEIGHT;
	t->nwait -= i + 1;
	memmove(t->wait, t->wait + i + 1, (size_t)t->nwait * sizeof t->wait[0]);
}

static void on_pulse(struct gw_tacho *t, double tp)
{
	t->st.pulses++;
	if (t->locked && tp - t->t_last > t->o.timeout_s)
		gw_tacho_reset(t);
	t->last_pulse_s = tp;
	if (t->npre && tp - t->pre[t->npre - 1] > t->o.timeout_s)
		t->npre = 0;
	if (tp > t->last_time_s)
		t->last_time_s = tp;
	if (!t->locked) {
		if (t->npre && tp <= t->pre[t->npre - 1]) {
			t->st.extra++;
			return;
		}
		try_lock(t, tp);
		return;
	}
	if (tp <= (t->nwait ? t->wait[t->nwait - 1] : t->t_last)) {
		t->st.extra++;
		return;
	}
	/* tp may confirm more than one waiting pulse (the one after an accepted one too) */
	for (;;) {
		long k = 0, k2 = 0;
		double res = 0, res2 = 0;
		int best = choose(t, tp, false, &k, &res);
		const int early = choose(t, tp, true, &k2, &res2);

		/* a pulse that two later ones confirm is not dropped for a later one */
		if (early >= 0 && (best < 0 || early < best)) {
			best = early;
			k = k2;
			res = res2;
		}
		if (best < 0)
			break;
		take(t, best, k, res);
	}
	/* waiting pulses that no later pulse can confirm any more count as extra */
	while (t->nwait && t->wait[0] - t->t_last > (MAX_FILL + t->o.tolerance) * t->period) {
		memmove(t->wait, t->wait + 1, (size_t)--t->nwait * sizeof t->wait[0]);
		t->st.extra++;
	}
	if (t->nwait == CANDS || tp - t->t_last > (MAX_FILL + 1 + t->o.tolerance) * t->period) {
		t->st.extra += (uint64_t)t->nwait;
		relock(t, tp);
		return;
	}
	t->wait[t->nwait++] = tp;
}

void gw_tacho_advance(struct gw_tacho *t, double t_s)
{
	if (t_s > t->last_time_s)
		t->last_time_s = t_s;
	if (t->locked && t_s - t->t_last > t->o.timeout_s)
		gw_tacho_reset(t);
}

void gw_tacho_push(struct gw_tacho *t, const float *x, size_t n, size_t stride)
{
	const float thr = (float)t->o.threshold_v, hi = (float)(t->o.threshold_v + t->o.hysteresis_v),
		    lo = (float)(t->o.threshold_v - t->o.hysteresis_v);
	float prev = t->prev;

	for (size_t i = 0; i < n; i++) {
		/* Most samples change nothing but prev: below the threshold while low (then also
		 * below hi and no crossing can start), not below lo while high (lo = thr without
		 * hysteresis). Those runs are skipped in a loop of a compare each, so the trigger
		 * costs a few instructions a sample instead of twenty. A NaN ends a low run (it is
		 * not below) and is taken by the full test, as before; it never ends a high one. */
		if (!t->high) {
			while (i < n && x[i * stride] < thr)
				i++;
		} else {
			while (i < n && !(x[i * stride] < lo))
				i++;
		}
		if (i == n) {
			prev = x[(n - 1) * stride];
			break;
		}
		if (i > 0)
			prev = x[(i - 1) * stride];
		float v = x[i * stride];
		uint64_t s = t->n + i;

		if (!t->high) {
			if (s > 0 && prev < thr && v >= thr) {
				t->cand = (double)(s - 1) + (double)(thr - prev) / (double)(v - prev);
				t->have_cand = true;
			}
			if (v > hi || (t->o.hysteresis_v == 0 && v >= thr)) {
				t->high = true;
				if (t->have_cand)
					on_pulse(t, t->cand / t->o.rate_hz);
				t->have_cand = false;
			}
		} else if (v < lo || (t->o.hysteresis_v == 0 && v < thr)) {
			t->high = false;
			t->have_cand = false;
		}
		prev = v;
	}
	t->prev = prev;
	t->n += n;
	if (n)
		gw_tacho_advance(t, (double)(t->n - 1) / t->o.rate_hz);
}

void gw_tacho_push_pulses(struct gw_tacho *t, const double *times_s, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		if (!isfinite(times_s[i]) || (t->locked && times_s[i] <= t->t_last)) {
			t->st.pulses++;
			t->st.extra++;
			continue;
		}
		on_pulse(t, times_s[i]);
	}
}

void gw_tacho_push_angle(struct gw_tacho *t, double t_s, double revs)
{
	if (!isfinite(t_s) || !isfinite(revs))
		return;
	if (t->head) {
		uint64_t l = (t->head - 1) & KMASK;

		if (t_s - t->kt[l] > t->o.timeout_s) {
			gw_tacho_reset(t);
		} else if (t_s <= t->kt[l] || revs * t->o.ratio < t->kth[l]) {
			t->st.extra++;
			return;
		}
	}
	if (t_s > t->last_time_s)
		t->last_time_s = t_s;
	t->locked = true;
	t->t_last = t_s;
	t->st.pulses++;
	t->st.accepted++;
	add_knot(t, t_s, revs * t->o.ratio);
}

double gw_tacho_known_from(const struct gw_tacho *t)
{
	return t->head >= 3 ? t->kt[t->tail & KMASK] : NAN;
}

double gw_tacho_known_until(const struct gw_tacho *t)
{
	return t->head >= 3 ? t->kt[(t->head - 2) & KMASK] : NAN;
}

uint64_t gw_tacho_epoch(const struct gw_tacho *t)
{
	return t->epoch;
}

/* Segment [i, i+1] usable when its end slope is final: i + 1 <= head - 2. */
static bool seg_ok(const struct gw_tacho *t, uint64_t i)
{
	return i >= t->tail && i + 2 < t->head;
}

/* The cubic of a segment of length h from (y0, slope m0 / h) to (y1, m1 / h) at s in [0, 1] */
static inline void hermite_eval(double y0, double m0, double y1, double m1, double h, double s,
				double *th, double *dth)
{
	const double s2 = s * s, s3 = s2 * s;

	*th = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * y1 +
	      (s3 - s2) * m1;
	if (dth)
		*dth = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * y1 +
			(3 * s2 - 2 * s) * m1) / h;
}

static void hermite(const struct gw_tacho *t, uint64_t i, double s, double *th, double *dth)
{
	const double t0 = t->kt[i & KMASK], t1 = t->kt[(i + 1) & KMASK];
	const double y0 = t->kth[i & KMASK], y1 = t->kth[(i + 1) & KMASK];
	const double h = t1 - t0, m0 = t->km[i & KMASK] * h, m1 = t->km[(i + 1) & KMASK] * h;

	hermite_eval(y0, m0, y1, m1, h, s, th, dth);
}

int gw_tacho_angle(struct gw_tacho *t, double t_s, double *revs, double *rev_per_s)
{
	uint64_t i = t->cursor < t->tail ? t->tail : t->cursor;

	if (t->head < 3 || !(t_s >= t->kt[t->tail & KMASK]) || t_s > gw_tacho_known_until(t))
		return -EAGAIN;
	while (i > t->tail && t_s < t->kt[i & KMASK])
		i--;
	while (seg_ok(t, i + 1) && t_s >= t->kt[(i + 1) & KMASK])
		i++;
	if (!seg_ok(t, i))
		return -EAGAIN;
	t->cursor = i;
	double d;

	hermite(t, i, (t_s - t->kt[i & KMASK]) / (t->kt[(i + 1) & KMASK] - t->kt[i & KMASK]), revs,
		&d);
	if (rev_per_s)
		*rev_per_s = d;
	return 0;
}

int gw_tacho_time_at(struct gw_tacho *t, double revs, double *t_s, double *rev_per_s)
{
	uint64_t i = t->cursor < t->tail ? t->tail : t->cursor;

	if (t->head < 3 || !(revs >= t->kth[t->tail & KMASK]) ||
	    revs > t->kth[(t->head - 2) & KMASK])
		return -EAGAIN;
	while (i > t->tail && revs < t->kth[i & KMASK])
		i--;
	while (seg_ok(t, i + 1) && revs >= t->kth[(i + 1) & KMASK])
		i++;
	if (!seg_ok(t, i))
		return -EAGAIN;
	t->cursor = i;

	const double y0 = t->kth[i & KMASK], y1 = t->kth[(i + 1) & KMASK];
	const double t0 = t->kt[i & KMASK], h = t->kt[(i + 1) & KMASK] - t0;
	/* the segment's knots once, not at every step (hermite() computes the same) */
	const double m0 = t->km[i & KMASK] * h, m1 = t->km[(i + 1) & KMASK] * h;
	double lo = 0, hi = 1, s = y1 > y0 ? (revs - y0) / (y1 - y0) : 0, th, d = 0;

	/* Newton inside a shrinking bracket: the cubic is monotone, so this converges in a few
	 * steps and never leaves the segment. */
	for (int it = 0; it < 30; it++) {
		hermite_eval(y0, m0, y1, m1, h, s, &th, &d);
		double f = th - revs;

		if (fabs(f) < 1e-13 * (1 + fabs(revs)))
			break;
		if (f > 0)
			hi = s;
		else
			lo = s;
		double ns = d > 0 ? s - f / (d * h) : 0.5 * (lo + hi);

		if (!(ns > lo && ns < hi))
			ns = 0.5 * (lo + hi);
		if (hi - lo < 1e-15)
			break;
		s = ns;
	}
	*t_s = t0 + s * h;
	if (rev_per_s)
		*rev_per_s = d;
	return 0;
}

void gw_tacho_release(struct gw_tacho *t, double t_s)
{
	while (t->tail + 3 < t->head && t->kt[(t->tail + 1) & KMASK] < t_s)
		t->tail++;
	if (t->cursor < t->tail)
		t->cursor = t->tail;
}

void gw_tacho_stats(const struct gw_tacho *t, struct gw_tacho_stats *s)
{
	*s = t->st;
}

double gw_tacho_last_pulse(const struct gw_tacho *t)
{
	return t->last_pulse_s;
}

int gw_tacho_knot(const struct gw_tacho *t, uint64_t back, double *t_s, double *revs)
{
	if (t->head < 2 || back >= t->head - t->tail)
		return -EAGAIN;
	const uint64_t i = (t->head - 1 - back) & KMASK;

	*t_s = t->kt[i];
	*revs = t->kth[i];
	return 0;
}
