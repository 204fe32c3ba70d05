#include "alarmstate.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>

/* Siegmund's correction of the threshold for the overshoot of a discrete-time walk with
 * standard normal steps: 2 x 0.583 (E max of the ladder height, zeta(1/2) / sqrt(2 pi)). */
#define SIEGMUND_B 1.166

struct gw_alarmstate {
	struct gw_alarmstate_opts o;
	double k, h, cap;
	double alert[GW_ALARMSTATE_MAX_COMPONENTS], danger[GW_ALARMSTATE_MAX_COMPONENTS];
	enum gw_level level[GW_ALARMSTATE_MAX_COMPONENTS];
	double last_end_s;
	bool have_end;
	enum gw_level state, acked_level;
	bool acked;
	unsigned long age;
};

double gw_alarmstate_arl(double h, double k, double mu)
{
	const double d = mu - k, b = h + SIEGMUND_B;

	if (fabs(d) < 1e-9)
		return b * b;
	return (exp(-2 * d * b) + 2 * d * b - 1) / (2 * d * d);
}

/* The in-control run length of the one-block bound: one unit block alone crosses h when
 * z > h + k, for a standard normal z once in 1 / P(z > h + k) blocks. */
static double jump_arl(double h, double k, double mu)
{
	(void)mu;
	return 1 / (0.5 * erfc((h + k) / M_SQRT2));
}

/* The h >= 0 at which arl_of(h) reaches arl (units of data); both grow with h. */
static double solve(double (*arl_of)(double, double, double), double k, double arl)
{
	double lo = 0, hi = 1;

	if (arl_of(0, k, 0) >= arl)
		return 0;
	while (arl_of(hi, k, 0) < arl && hi < 1e6)
		hi *= 2;
	for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; i++) {
		const double mid = 0.5 * (lo + hi);

		if (arl_of(mid, k, 0) < arl)
			lo = mid;
		else
			hi = mid;
	}
	return 0.5 * (lo + hi);
}

/* Siegmund's approximation is made for a walk of many small steps; with k = alert_z / 2 =
 * 3 a false alarm is mostly one block's excursion, which it underrates (by 2.6 times at the
 * shipped rate), so h is the larger of the two. */
static double solve_threshold(double k, double arl)
{
	return fmax(solve(gw_alarmstate_arl, k, arl), solve(jump_arl, k, arl));
}

int gw_alarmstate_new(const struct gw_alarmstate_opts *o, struct gw_alarmstate **out)
{
	struct gw_alarmstate *s;

	if (!(o->false_alarms_per_h > 0) || !isfinite(o->false_alarms_per_h) ||
	    !(o->unit_s > 0) || !isfinite(o->unit_s) || !(o->alert_z > 0) ||
	    !(o->danger_z >= o->alert_z) || !isfinite(o->danger_z) || !(o->hysteresis >= 0) ||
	    o->n < 1 || o->n > GW_ALARMSTATE_MAX_COMPONENTS)
		return -EINVAL;
	s = calloc(1, sizeof *s);
	if (!s)
		return -ENOMEM;
	s->o = *o;
	s->k = o->alert_z / 2;
	s->h = solve_threshold(s->k, o->n * 3600 / (o->false_alarms_per_h * o->unit_s));
	s->cap = s->h + o->alert_z;
	*out = s;
	return 0;
}

void gw_alarmstate_free(struct gw_alarmstate *s)
{
	free(s);
}

double gw_alarmstate_threshold(const struct gw_alarmstate *s)
{
	return s->h;
}

static double step(double stat, double inc, double cap)
{
	return fmin(cap, fmax(0, stat + inc));
}

/* A level held stays while its statistic is above 0 and at least h - hysteresis. */
static bool holds(const struct gw_alarmstate *s, double stat, bool held)
{
	return stat >= s->h || (held && stat > 0 && stat >= s->h - s->o.hysteresis);
}

bool gw_alarmstate_update(struct gw_alarmstate *s, const struct gw_alarmstate_block *b)
{
	const double span = b->t_end_s - b->t_start_s;
	const bool was_acked = s->acked;
	const enum gw_level was = s->state;
	double fresh, l, f, wz, wk;
	bool any = false;

	for (int c = 0; c < s->o.n; c++)
		any = any || !isnan(b->z[c]);
	if (!any || !(span > 0) || !isfinite(span))
		return false;
	/* only what no earlier block counted: an overlapping block brings its hop */
	fresh = span;
	if (s->have_end && b->t_end_s > s->last_end_s && b->t_start_s < s->last_end_s)
		fresh = b->t_end_s - s->last_end_s;
	s->last_end_s = b->t_end_s;
	s->have_end = true;
	l = span / s->o.unit_s;
	f = fresh / span;
	wz = f * sqrt(l);
	wk = l >= 1 ? f * l : wz;
	s->state = GW_LEVEL_OK;
	for (int c = 0; c < s->o.n; c++) {
		const double z = b->z[c];
		enum gw_level lv = GW_LEVEL_OK;

		if (!isnan(z)) {
			s->alert[c] = step(s->alert[c], wz * z - wk * s->k, s->cap);
			s->danger[c] = step(s->danger[c],
					    wz * (z - (s->o.danger_z - s->o.alert_z)) - wk * s->k,
					    s->cap);
			if (b->severe && b->severe[c] && s->alert[c] >= s->h)
				s->danger[c] = fmax(s->danger[c], s->h);
		}
		if (holds(s, s->danger[c], s->level[c] == GW_LEVEL_DANGER))
			lv = GW_LEVEL_DANGER;
		else if (holds(s, s->alert[c], s->level[c] >= GW_LEVEL_ALERT))
			lv = GW_LEVEL_ALERT;
		s->level[c] = lv;
		if (lv > s->state)
			s->state = lv;
	}
	if (s->state == GW_LEVEL_OK || s->state > s->acked_level)
		s->acked = false;
	s->age = s->state == was ? s->age + 1 : 0;
	return s->state != was || s->acked != was_acked;
}

void gw_alarmstate_inherit(struct gw_alarmstate *s, const struct gw_alarmstate *old)
{
	if (!old || old->o.n != s->o.n)
		return;
	for (int c = 0; c < s->o.n; c++) {
		s->alert[c] = fmin(old->alert[c], s->cap);
		s->danger[c] = fmin(old->danger[c], s->cap);
		s->level[c] = old->level[c];
	}
	s->last_end_s = old->last_end_s;
	s->have_end = old->have_end;
	s->state = old->state;
	s->acked = old->acked;
	s->acked_level = old->acked_level;
	s->age = old->age;
}

enum gw_level gw_alarmstate_state(const struct gw_alarmstate *s)
{
	return s->state;
}

bool gw_alarmstate_acked(const struct gw_alarmstate *s)
{
	return s->acked;
}

unsigned long gw_alarmstate_age(const struct gw_alarmstate *s)
{
	return s->age;
}

enum gw_level gw_alarmstate_level(const struct gw_alarmstate *s, int c)
{
	return c >= 0 && c < s->o.n ? s->level[c] : GW_LEVEL_OK;
}

double gw_alarmstate_alert_stat(const struct gw_alarmstate *s, int c)
{
	return c >= 0 && c < s->o.n ? s->alert[c] : 0;
}

double gw_alarmstate_danger_stat(const struct gw_alarmstate *s, int c)
{
	return c >= 0 && c < s->o.n ? s->danger[c] : 0;
}

bool gw_alarmstate_quiet(const struct gw_alarmstate *s)
{
	for (int c = 0; c < s->o.n; c++)
		if (s->alert[c] > 0)
			return false;
	return true;
}

json_t *gw_alarmstate_json(const struct gw_alarmstate *s, const char *const *names)
{
	json_t *o = json_pack("{s:f, s:f, s:f}", "threshold", s->h, "false_alarms_per_h",
			      s->o.false_alarms_per_h, "unit_s", s->o.unit_s);

	for (int c = 0; o && c < s->o.n; c++)
		json_object_set_new(o, names[c], json_pack("{s:f, s:f, s:s}", "alert", s->alert[c],
							   "danger", s->danger[c], "level",
							   gw_level_name(s->level[c])));
	return o;
}

int gw_alarmstate_ack(struct gw_alarmstate *s)
{
	if (s->state == GW_LEVEL_OK)
		return -ENOENT;
	s->acked = true;
	s->acked_level = s->state;
	return 0;
}
