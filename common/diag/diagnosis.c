#include "diagnosis.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NS 41               /* severities scanned: 0 and a log grid */
#define SEV_LO 0.01
#define HUBER_C 3.0
#define RING_STEP_DB 0.5
#define RING_MAX_DB 80.0
#define RING_STEPS ((int)(RING_MAX_DB / RING_STEP_DB))
#define MAX_GRID 16
/* How far the predicted leakage may be off (dB) */
#define LEAK_TOL_DB 6.0

struct line {
	const struct gw_dfeat *f;
	double d, s;             /* deviation and spread, dB */
	double c_pow;            /* reference level as a power ratio */
	/* excess power of spall / crack at each scanned severity: the line's own, and what the
	 * other lines leak into its reading at this resolution */
	double own_sp[NS], own_cr[NS], leak_sp[NS], leak_cr[NS];
};

/* What the signatures predict this analysis reads at every signature line: the healthy
 * power and each grid run's excess power, summed over the lines that reach the reading
 * (gw_sig_weight). Made again when the operating point or the block resolution changes. */
struct predict {
	bool valid;
	double op_rpm, op_load, bins_per_order;
	size_t n_sp, n_cr;
	const struct gw_sig_run *sp[MAX_GRID], *cr[MAX_GRID];
	double gs_sp[MAX_GRID], gs_cr[MAX_GRID]; /* grid severities */
	bool have_h;
	double *h;               /* n_keys */
	double *e_sp[MAX_GRID], *e_cr[MAX_GRID];
};

struct gw_diag {
	struct gw_diagnosis_cfg o;
	double full_scale_v;
	const struct gw_baseline *base;
	struct gw_baseline_ref ref;     /* the baseline's reference at the block's speed */
	char learned[224];              /* the speeds and lengths the baseline has learned */
	const struct gw_signatures *sig;
	double sev[NS];
	double chi[NS][NS];
	struct line line[GW_DFEAT_MAX];
	double rise_scratch[GW_DFEAT_MAX];
	size_t n;
	struct predict pr;
	double *pr_store;
	double *pr_scratch;      /* n_keys, for the median */
	size_t *by_order;        /* the signature's keys by increasing order */
	bool *pr_dup;            /* a signature line at the order of an earlier one */
};

const char *gw_diag_status_name(enum gw_diag_status s)
{
	static const char *const names[] = { "diagnosed", "gated", "sensor_fault",
					     "not_learned" };

	return (unsigned)s < sizeof names / sizeof *names ? names[s] : "?";
}

int gw_diagnosis_cfg_check(const struct gw_diagnosis_cfg *o, struct gw_check *c)
{
	static const char *const z[] = { "alert_z", "danger_z", NULL };

	if (o->danger_z < o->alert_z)
		return gw_check_fail(c, z, "danger_z (%g) must not be below alert_z (%g)",
				     o->danger_z, o->alert_z);
	return 0;
}

void gw_diagnosis_alarm_opts(const struct gw_diagnosis_cfg *o, struct gw_alarmstate_opts *out)
{
	*out = (struct gw_alarmstate_opts){ .false_alarms_per_h = o->false_alarms_per_h,
					    .unit_s = o->evidence_unit_s, .alert_z = o->alert_z,
					    .danger_z = o->danger_z, .hysteresis = o->hysteresis_z,
					    .n = GW_DGROUP_COUNT };
}

struct order_of {
	double order;
	size_t key;
};

static int cmp_by_order(const void *a, const void *b)
{
	const struct order_of *x = a, *y = b;

	return (x->order > y->order) - (x->order < y->order);
}

int gw_diag_new(const struct gw_diagnosis_cfg *o, double full_scale_v,
		const struct gw_baseline *baseline, const struct gw_signatures *sig,
		struct gw_diag **out, char err[GW_ERR_MAX])
{
	struct gw_diag *d;
	double smax = 1;

	if (!baseline && !sig) {
		snprintf(err, GW_ERR_MAX, "the diagnosis needs a healthy baseline ([baseline] path) "
			 "or the model's signatures ([signatures] path) to compare with");
		return -EINVAL;
	}
	d = calloc(1, sizeof *d);
	if (!d) {
		snprintf(err, GW_ERR_MAX, "out of memory");
		return -ENOMEM;
	}
	d->o = *o;
	d->full_scale_v = full_scale_v;
	d->base = baseline;
	if (baseline)
		gw_baseline_learned_text(baseline, d->learned, sizeof d->learned);
	d->sig = sig;
	for (size_t r = 0; sig && r < sig->n_runs; r++) {
		smax = fmax(smax, sig->runs[r].spall_severity);
		smax = fmax(smax, sig->runs[r].crack_severity);
	}
	d->sev[0] = 0;
	for (int j = 1; j < NS; j++)
		d->sev[j] = SEV_LO * pow(2 * smax / SEV_LO, (double)(j - 1) / (NS - 2));
	if (sig && sig->n_keys) {
		const size_t nk = sig->n_keys;

		d->pr_store = calloc(nk * (1 + 2 * MAX_GRID), sizeof *d->pr_store);
		d->pr_dup = calloc(nk, sizeof *d->pr_dup);
		d->pr_scratch = calloc(nk, sizeof *d->pr_scratch);
		d->by_order = calloc(nk, sizeof *d->by_order);
		if (!d->pr_store || !d->pr_dup || !d->pr_scratch || !d->by_order) {
			gw_diag_free(d);
			snprintf(err, GW_ERR_MAX, "out of memory");
			return -ENOMEM;
		}
		d->pr.h = d->pr_store;
		for (int g = 0; g < MAX_GRID; g++) {
			d->pr.e_sp[g] = d->pr_store + nk * (size_t)(1 + g);
			d->pr.e_cr[g] = d->pr_store + nk * (size_t)(1 + MAX_GRID + g);
		}
		struct order_of *oo = malloc(nk * sizeof *oo);

		if (!oo) {
			gw_diag_free(d);
			snprintf(err, GW_ERR_MAX, "out of memory");
			return -ENOMEM;
		}
		for (size_t j = 0; j < nk; j++)
			oo[j] = (struct order_of){ sig->orders[j], j };
		qsort(oo, nk, sizeof *oo, cmp_by_order);
		for (size_t j = 0; j < nk; j++)
			d->by_order[j] = oo[j].key;
		free(oo);
		/* a line at the order of another (a shared family line, held twice) counts once:
		 * the first of each group of equal orders */
		for (size_t q = 1, head = 0; q < nk; q++) {
			const size_t i = d->by_order[head], j = d->by_order[q];

			if (fabs(sig->orders[i] - sig->orders[j]) < 1e-6 &&
			    sig->envelope[i] == sig->envelope[j])
				d->pr_dup[j] = true;
			else
				head = q;
		}
	}
	*out = d;
	return 0;
}

void gw_diag_free(struct gw_diag *d)
{
	if (!d)
		return;
	free(d->pr_store);
	free(d->pr_scratch);
	free(d->by_order);
	free(d->pr_dup);
	free(d);
}

const char *gw_diag_reference(const struct gw_diag *d)
{
	return d->base ? "baseline" : "model";
}

static double huber(double r)
{
	r = fabs(r);
	return r <= HUBER_C ? r * r : 2 * HUBER_C * r - HUBER_C * HUBER_C;
}

static double pow_of_db(double db)
{
	return pow(10, db / 10);
}

/* Excess power at severity s from grid points (sev[g], e[g]) sorted by severity. */
static double excess_at(const double *gs, const double *ge, size_t n, double s)
{
	if (!n || s <= 0)
		return 0;
	if (s <= gs[0])
		return ge[0] * (s / gs[0]) * (s / gs[0]);
	for (size_t g = 0; g + 1 < n; g++)
		if (s <= gs[g + 1]) {
			const double t = log(s / gs[g]) / log(gs[g + 1] / gs[g]);

			if (ge[g] > 0 && ge[g + 1] > 0)
				return exp(log(ge[g]) + t * (log(ge[g + 1]) - log(ge[g])));
			return ge[g] + t * (ge[g + 1] - ge[g]);
		}
	return ge[n - 1] * (s / gs[n - 1]) * (s / gs[n - 1]);
}


static int cmp_double(const void *a, const void *b)
{
	const double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/* How a line was read: its noise floor differs (a Hann reading takes the largest value
 * within half a bin, a rectangular one a single bin; the envelope is another spectrum). */
static int reading_of(const struct gw_dfeat *f)
{
	return f->envelope ? 2 : f->on_bin ? 0 : 1;
}

/* The median level of sensor s's lines read like f in the block (of all its lines when
 * fewer than 3 are): its noise floor. */
static double block_floor_db(const struct gw_dvec *v, int sensor, int reading)
{
	double xs[GW_DFEAT_MAX];
	size_t n = 0;

	for (size_t i = 0; i < v->n; i++)
		if (v->f[i].sensor == sensor && reading_of(&v->f[i]) == reading)
			xs[n++] = v->f[i].db;
	if (n < 3) {
		n = 0;
		for (size_t i = 0; i < v->n; i++)
			if (v->f[i].sensor == sensor)
				xs[n++] = v->f[i].db;
	}
	if (!n)
		return -300;
	qsort(xs, n, sizeof *xs, cmp_double);
	/* the median, not a lower quantile: a fault raises the floor it is measured against
	 * and so loses some evidence, but the other component never gains any (a lower quantile
	 * gave more evidence and, at 8 and 16 revolutions, wrong calls at z 6 to 10) */
	return xs[n / 2];
}

static bool sensor_checks(const struct gw_diag *d, const struct gw_dvec *v,
			  struct gw_diag_result *out)
{
	size_t used = 0;

	for (size_t s = 0; s < v->n_sensors; s++) {
		const struct gw_dsensor *ds = &v->sensor[s];
		const char *kind = NULL;

		if (ds->std_g < d->o.flat_g)
			kind = "flat_line";
		else if (ds->peak_v >= d->o.clip_fraction * d->full_scale_v)
			kind = "clipping";
		if (!kind)
			continue;
		struct gw_diag_sensor_fault *sf = &out->sensor_fault[out->n_sensor_faults++];

		snprintf(sf->sensor, sizeof sf->sensor, "%s", ds->name);
		sf->kind = kind;
		if (used < sizeof out->reason)
			used += (size_t)snprintf(out->reason + used, sizeof out->reason - used,
						 "%s%s: %s (std %.2g g, peak %.3g V of %.3g V full scale)",
						 used ? "; " : "", ds->name,
						 kind[0] == 'f' ? "flat line" : "clipping", ds->std_g,
						 ds->peak_v, d->full_scale_v);
	}
	return out->n_sensor_faults > 0;
}

static void reset(struct gw_diag_result *out, const struct gw_diag *d, double rpm)
{
	memset(out, 0, sizeof *out);
	out->reference = d ? gw_diag_reference(d) : "baseline";
	out->rpm = rpm;
	out->score = NAN;
	for (int g = 0; g < GW_DGROUP_COUNT; g++)
		out->z[g] = NAN;
}

void gw_diag_no_tacho(double seconds, struct gw_diag_result *out)
{
	reset(out, NULL, 0);
	out->status = GW_DIAG_SENSOR_FAULT;
	out->n_sensor_faults = 1;
	snprintf(out->sensor_fault[0].sensor, sizeof out->sensor_fault[0].sensor, "tacho");
	out->sensor_fault[0].kind = "no_tacho";
	snprintf(out->reason, sizeof out->reason, "tacho: no speed for %.0f s (no pulses, or too "
		 "few to track the shaft angle)", seconds);
}

/* What the configured analysis reads at signature line k from the per-line powers p[]
 * (those of other lines counted only from min_p up). */
static double predicted(const struct gw_diag *d, size_t k, const double *p, double bpo,
			double min_p)
{
	const struct gw_signatures *sig = d->sig;
	const double pos = sig->orders[k] * bpo;
	const bool on_bin = fabs(pos - round(pos)) < 1e-3;
	double sum = 0;

	/* the lines within LEAK_BINS of the reading (the signature's keys sorted by order):
	 * beyond, a Hann reading takes under -100 dB and a rectangular one under -55 dB */
	const double reach = (on_bin ? 256.0 : 64.0) / bpo;
	size_t lo = 0, hi = sig->n_keys;

	while (lo < hi) {
		const size_t mid = (lo + hi) / 2;

		if (sig->orders[d->by_order[mid]] < sig->orders[k] - reach)
			lo = mid + 1;
		else
			hi = mid;
	}
	sum = p[k] > 0 && isfinite(p[k]) ? p[k] : 0;
	for (size_t q = lo; q < sig->n_keys && sig->orders[d->by_order[q]] <= sig->orders[k] + reach;
	     q++) {
		const size_t j = d->by_order[q];

		if (j == k || d->pr_dup[j] || fabs(sig->orders[j] - sig->orders[k]) < 1e-6)
			continue;
		if (!isfinite(p[j]) || !(p[j] > 0) || p[j] < min_p)
			continue;
		sum += p[j] * gw_sig_weight(sig, (int)k, (int)j, bpo, on_bin);
	}
	return sum;
}

/* The signatures' predictions at the operating point nearest to v, for v's resolution. */
static void predict_for(struct gw_diag *d, const struct gw_dvec *v)
{
	struct predict *pr = &d->pr;
	const struct gw_sig_run *h[1], **sp = pr->sp, **cr = pr->cr;
	double op_rpm, op_load;
	const double bpo = v->bins_per_order > 0 ? v->bins_per_order : 1;

	if (!d->sig || gw_sig_nearest_op(d->sig, v->rpm_mean, NAN, &op_rpm, &op_load) < 0) {
		pr->valid = false;
		return;
	}
	if (pr->valid && pr->op_rpm == op_rpm && pr->op_load == op_load &&
	    pr->bins_per_order == bpo)
		return;
	pr->valid = true;
	pr->op_rpm = op_rpm;
	pr->op_load = op_load;
	pr->bins_per_order = bpo;
	pr->have_h = gw_sig_runs_at(d->sig, GW_SIG_HEALTHY, op_rpm, op_load, h, 1) == 1;
	pr->n_sp = gw_sig_runs_at(d->sig, GW_SIG_SPALL, op_rpm, op_load, sp, MAX_GRID);
	pr->n_cr = gw_sig_runs_at(d->sig, GW_SIG_CRACK, op_rpm, op_load, cr, MAX_GRID);
	/* the healthy run's lines: 10 dB above its median bin. The noise between them is the
	 * block's own floor (prepare), not to be counted twice */
	double h_lines = INFINITY;

	if (pr->have_h) {
		size_t n = 0;

		for (size_t k = 0; k < d->sig->n_keys; k++)
			if (isfinite(h[0]->pow[k]))
				d->pr_scratch[n++] = h[0]->pow[k];
		if (n) {
			qsort(d->pr_scratch, n, sizeof *d->pr_scratch, cmp_double);
			h_lines = 10 * d->pr_scratch[n / 2];
		}
	}
	for (size_t g = 0; g < pr->n_sp; g++)
		pr->gs_sp[g] = sp[g]->spall_severity;
	for (size_t g = 0; g < pr->n_cr; g++)
		pr->gs_cr[g] = cr[g]->crack_severity;
	for (size_t k = 0; k < d->sig->n_keys; k++) {
		if (!d->sig->named[k]) {
			pr->h[k] = NAN;
			for (size_t g = 0; g < pr->n_sp; g++)
				pr->e_sp[g][k] = NAN;
			for (size_t g = 0; g < pr->n_cr; g++)
				pr->e_cr[g][k] = NAN;
			continue;
		}
		pr->h[k] = pr->have_h && isfinite(h[0]->pow[k]) ?
			   predicted(d, k, h[0]->pow, bpo, h_lines) : NAN;
		for (size_t g = 0; g < pr->n_sp; g++)
			pr->e_sp[g][k] = predicted(d, k, sp[g]->excess, bpo, 0);
		for (size_t g = 0; g < pr->n_cr; g++)
			pr->e_cr[g][k] = predicted(d, k, cr[g]->excess, bpo, 0);
	}
}

/* Fill the line table: references, deviations and the signatures' excess powers. */
static void prepare(struct gw_diag *d, const struct gw_dvec *v)
{
	const struct predict *pr = &d->pr;
	double floor_db[GW_MAX_SENSORS][3];

	predict_for(d, v);
	for (size_t s = 0; s < v->n_sensors && !d->base; s++)
		for (int rd = 0; rd < 3; rd++)
			floor_db[s][rd] = block_floor_db(v, (int)s, rd);
	d->n = 0;
	for (size_t i = 0; i < v->n; i++) {
		const struct gw_dfeat *f = &v->f[i];
		const int k = pr->valid ? gw_sig_key_index(d->sig, gw_dfeat_key(f)) : -1;
		struct line *l = &d->line[d->n];
		double c, s;

		/* the signatures hold the envelope's fault lines only, not the envelope spectrum
		 * around them: coarser than the signatures' blocks, what leaks into an envelope
		 * reading cannot be predicted (at 8 revolutions a spall's envelope line sits in
		 * the bin of env.sun3), so the envelope is not matched there */
		if (pr->valid && f->envelope && v->bins_per_order < d->sig->block_revs - 1e-6)
			continue;
		if (d->base) {
			if (gw_baseline_ref_lookup(d->base, &d->ref, f->name, &c, &s) < 0)
				continue;
		} else {
			if (k < 0 || !isfinite(pr->h[k]))
				continue;
			c = 10 * log10(pr->h[k] + pow_of_db(floor_db[f->sensor][reading_of(f)]));
			s = d->o.model_spread_db;
		}
		l->f = f;
		l->d = f->db - c;
		l->s = fmax(s, d->o.spread_floor_db);
		l->c_pow = pow_of_db(c);
		for (int pass = 0; pass < 2; pass++) {
			const size_t nr = k < 0 ? 0 : pass ? pr->n_cr : pr->n_sp;
			const struct gw_sig_run *const *runs = pass ? pr->cr : pr->sp;
			double gs[MAX_GRID], ge[MAX_GRID], go[MAX_GRID];
			size_t ng = 0;
			double *own = pass ? l->own_cr : l->own_sp, *leak = pass ? l->leak_cr : l->leak_sp;

			for (size_t g = 0; g < nr; g++) {
				gs[ng] = pass ? pr->gs_cr[g] : pr->gs_sp[g];
				ge[ng] = pass ? pr->e_cr[g][k] : pr->e_sp[g][k];
				go[ng] = fmin(runs[g]->excess[k], ge[ng]);
				if (gs[ng] > 0 && isfinite(ge[ng]))
					ng++;
			}
			for (int j = 0; j < NS; j++) {
				own[j] = excess_at(gs, go, ng, d->sev[j]);
				leak[j] = fmax(excess_at(gs, ge, ng, d->sev[j]) - own[j], 0);
			}
		}
		d->n++;
	}
}

static double pred(const struct line *l, int a, int b)
{
	return 10 * log10((l->c_pow + l->own_sp[a] + l->own_cr[b] + l->leak_sp[a] +
			   l->leak_cr[b]) / l->c_pow);
}

/* The predicted deviation at (a, b), its leakage taken LEAK_TOL_DB low (hi false) or high. */
static double pred_at(const struct line *l, int a, int b, bool hi)
{
	const double t = pow(10, (hi ? LEAK_TOL_DB : -LEAK_TOL_DB) / 10);

	return 10 * log10((l->c_pow + l->own_sp[a] + l->own_cr[b] +
			   t * (l->leak_sp[a] + l->leak_cr[b])) / l->c_pow);
}

/* Misfit of line l at (a, b) with an extra rise (dB), through Huber's rho: the deviation
 * outside the range that the prediction's leakage allows, in spreads. What other lines leak
 * into a reading is predicted roughly (random relative phases, the Hann reading taken at
 * the nominal order: gw_sig_weight), so a line risen by leakage alone tells little; a line
 * risen by its own excess all it can. A wide range never helps a wrong prediction: a line
 * below it misses by its distance from the range's low end. */
static double miss(const struct line *l, int a, int b, double rise)
{
	const double x = l->d - rise;
	double r;

	if (l->leak_sp[a] + l->leak_cr[b] > 0) {
		const double lo = pred_at(l, a, b, false), hi = pred_at(l, a, b, true);

		r = x < lo ? x - lo : x > hi ? x - hi : 0;
	} else {
		r = x - pred(l, a, b);
	}
	return huber(r / l->s);
}

/* Best common rise of the ring lines over the prediction at (a, b): misfit removed. */
static double ring_fit(const struct gw_diag *d, int a, int b, double *rise_db)
{
	double base = 0, best = 0;

	*rise_db = 0;
	for (size_t i = 0; i < d->n; i++)
		if (d->line[i].f->group == GW_DGROUP_RING)
			base += miss(&d->line[i], a, b, 0);
	best = base;
	for (int step = 1; step <= RING_STEPS; step++) {
		const double r = step * RING_STEP_DB;
		double c = 0;

		for (size_t i = 0; i < d->n; i++)
			if (d->line[i].f->group == GW_DGROUP_RING)
				c += miss(&d->line[i], a, b, r);
		if (c < best) {
			best = c;
			*rise_db = r;
		}
	}
	return base - best;
}

/* Top lines by misfit removed going from (a0, b0) to (a1, b1) (+ ring rise for ring). */
static void evidence(const struct gw_diag *d, struct gw_diag_fault *f, int a0, int b0, int a1,
		     int b1, double ring_rise)
{
	double gain[GW_DIAG_MAX_EVIDENCE] = { 0 };

	f->n_evidence = 0;
	for (size_t i = 0; i < d->n; i++) {
		const struct line *l = &d->line[i];
		const double rise = f->component == GW_DGROUP_RING && l->f->group == GW_DGROUP_RING ?
				    ring_rise : 0;
		const double g = miss(l, a0, b0, 0) - miss(l, a1, b1, rise);
		size_t j;

		if (!(g > 0) || l->d < 2 * l->s)
			continue;
		if (f->n_evidence < GW_DIAG_MAX_EVIDENCE)
			j = f->n_evidence++;
		else if (g > gain[GW_DIAG_MAX_EVIDENCE - 1])
			j = GW_DIAG_MAX_EVIDENCE - 1;
		else
			continue;
		while (j > 0 && gain[j - 1] < g) {
			gain[j] = gain[j - 1];
			f->evidence[j] = f->evidence[j - 1];
			j--;
		}
		gain[j] = g;
		snprintf(f->evidence[j].feature, sizeof f->evidence[j].feature, "%s", l->f->name);
		f->evidence[j].order = l->f->order;
		f->evidence[j].db_over_baseline = l->d;
	}
}

/* The free common rise A >= 0 (dB) of group grp's lines over the reference: the misfit it
 * removes, and A. */
static double group_rise(const struct gw_diag *d, enum gw_dgroup grp, double *rise_db)
{
	double base = 0, best;

	*rise_db = 0;
	for (size_t i = 0; i < d->n; i++)
		if (d->line[i].f->group == grp)
			base += huber(d->line[i].d / d->line[i].s);
	best = base;
	for (int step = 1; step <= RING_STEPS; step++) {
		const double r = step * RING_STEP_DB;
		double c = 0;

		for (size_t i = 0; i < d->n; i++)
			if (d->line[i].f->group == grp)
				c += huber((d->line[i].d - r) / d->line[i].s);
		if (c < best) {
			best = c;
			*rise_db = r;
		}
	}
	return base - best;
}

/* Where the profile misfit m crosses lim between scan points x (inside) and y (outside),
 * interpolated linearly in log severity (linearly from severity 0). */
static double crossing(const struct gw_diag *d, const double *m, double lim, int x, int y)
{
	const double t = (lim - m[x]) / (m[y] - m[x]);
	const double sx = d->sev[x], sy = d->sev[y];

	if (!(t >= 0 && t <= 1))
		return sx;
	if (sx > 0 && sy > 0)
		return exp(log(sx) + t * (log(sy) - log(sx)));
	return sx + t * (sy - sx);
}

/* Severity and interval of one fault from the profile misfit m[x] = min over the other
 * fault's severity of chi2: the minimum refined by a parabola through the three scan
 * points around it (in log severity, where the scan is even), the interval where m is
 * within 1 of that minimum, its upper end NAN when it reaches the top of the scan. */
static void severity_interval(const struct gw_diag *d, bool planet, int best,
			      struct gw_diag_fault *f)
{
	double m[NS], m_min, sev = d->sev[best], width = INFINITY, ratio = 1;
	int lo = best, hi = best;

	for (int x = 0; x < NS; x++) {
		m[x] = INFINITY;
		for (int y = 0; y < NS; y++)
			m[x] = fmin(m[x], planet ? d->chi[x][y] : d->chi[y][x]);
	}
	m_min = m[best];
	if (best > 1 && best < NS - 1) {
		const double c = m[best - 1] - 2 * m[best] + m[best + 1];

		if (c > 0) {
			double t = (m[best - 1] - m[best + 1]) / (2 * c);

			t = fmin(fmax(t, -0.5), 0.5);
			m_min = m[best] - (m[best - 1] - m[best + 1]) * t / 4;
			ratio = d->sev[best + 1] / d->sev[best];
			sev = d->sev[best] * pow(ratio, t);
			/* m = m_min + c/2 (steps from the minimum)^2: within 1 for sqrt(2/c) steps */
			width = sqrt(2 / c);
		}
	}
	if (width <= 1) {
		/* narrower than a scan step: the parabola, not the scan, gives the ends */
		f->severity = sev;
		f->severity_low = sev * pow(ratio, -width);
		f->severity_high = sev * pow(ratio, width);
		return;
	}
	while (lo > 0 && m[lo - 1] <= m_min + 1)
		lo--;
	while (hi < NS - 1 && m[hi + 1] <= m_min + 1)
		hi++;
	f->severity = sev;
	f->severity_low = lo > 0 ? crossing(d, m, m_min + 1, lo, lo - 1) : 0;
	f->severity_high = hi < NS - 1 ? crossing(d, m, m_min + 1, hi, hi + 1) : NAN;
	/* a crossing inside the scan step around the minimum: never past the estimate */
	f->severity_low = fmin(f->severity_low, sev);
	if (isfinite(f->severity_high))
		f->severity_high = fmax(f->severity_high, sev);
}

/* The median deviation of group grp's lines that stand at least 2 spreads over the
 * reference (the evidence), dB; 0 when none does. */
static double median_rise(struct gw_diag *d, enum gw_dgroup grp)
{
	double *xs = d->rise_scratch;
	size_t n = 0;

	for (size_t i = 0; i < d->n; i++)
		if (d->line[i].f->group == grp && d->line[i].d >= 2 * d->line[i].s)
			xs[n++] = d->line[i].d;
	if (!n)
		return 0;
	qsort(xs, n, sizeof *xs, cmp_double);
	return n % 2 ? xs[n / 2] : (xs[n / 2 - 1] + xs[n / 2]) / 2;
}

static void evidence_rise(const struct gw_diag *d, struct gw_diag_fault *f)
{
	size_t m = 0;

	for (size_t i = 0; i < d->n && m < GW_DIAG_MAX_EVIDENCE; i++)
		if (d->line[i].f->group == f->component && d->line[i].d / d->line[i].s > 3) {
			snprintf(f->evidence[m].feature, sizeof f->evidence[m].feature, "%s",
				 d->line[i].f->name);
			f->evidence[m].order = d->line[i].f->order;
			f->evidence[m++].db_over_baseline = d->line[i].d;
		}
	f->n_evidence = m;
}

void gw_diag_block(struct gw_diag *d, const struct gw_dvec *v, struct gw_diag_result *out)
{
	int a_best = 0, b_best = 0, b_no_planet = 0, a_no_sun = 0;
	double chi_best = INFINITY, chi_no_planet = INFINITY, chi_no_sun = INFINITY;
	double ring_rise, ring_gain;
	const double list_z = d->o.alert_z;
	bool have_sig = false;

	reset(out, d, v->rpm_mean);
	if (sensor_checks(d, v, out)) {
		out->status = GW_DIAG_SENSOR_FAULT;
		return;
	}
	if (v->rpm_mean < d->o.min_rpm) {
		out->status = GW_DIAG_GATED;
		snprintf(out->reason, sizeof out->reason, "speed %.0f rpm is below min_rpm %.0f",
			 v->rpm_mean, d->o.min_rpm);
		return;
	}
	if (v->rpm_per_s > d->o.max_rpm_per_s) {
		out->status = GW_DIAG_GATED;
		snprintf(out->reason, sizeof out->reason, "speed changing %.0f rpm/s, above "
			 "max_rpm_per_s %.0f", v->rpm_per_s, d->o.max_rpm_per_s);
		return;
	}
	/* a speed the baseline has not learned is undecidable: never another bin's levels */
	if (d->base) {
		const bool varies = gw_baseline_speed_varies(v->rpm_min, v->rpm_max, v->rpm_mean);

		gw_baseline_ref_at(d->base, v->rpm_mean, v->bins_per_order, varies, &d->ref);
		if (!d->ref.learned) {
			const struct gw_baseline_bin_info *b = &d->ref.bin;

			out->status = GW_DIAG_NOT_LEARNED;
			snprintf(out->reason, sizeof out->reason, "not learned at this speed: %.0f "
				 "rpm, %g-revolution blocks%s: bin %.0f-%.0f rpm has %zu of the %d "
				 "blocks needed (learned: %s)", v->rpm_mean, b->carrier_revs,
				 varies ? " with a varying speed" : "", b->rpm_lo, b->rpm_hi, b->blocks,
				 GW_BASELINE_MIN_BLOCKS, d->learned);
			return;
		}
		/* the bins hold blocks whose speeds stay within one bin (the learner skips wider
		 * ones); a block spread over more than two bins averages levels its reference
		 * interpolated at the mean speed does not hold */
		const double bin = gw_baseline_bin_rpm(d->base);

		if (v->rpm_max - v->rpm_min > 2 * bin) {
			out->status = GW_DIAG_NOT_LEARNED;
			snprintf(out->reason, sizeof out->reason, "not learned at this speed: the "
				 "block spans %.0f-%.0f rpm, more than two %.0f rpm bins of the "
				 "baseline", v->rpm_min, v->rpm_max, bin);
			return;
		}
	}
	prepare(d, v);
	out->n_lines = d->n;
	if (!d->n) {
		out->status = GW_DIAG_GATED;
		snprintf(out->reason, sizeof out->reason, "no diagnostic line of this block is in "
			 "the %s", d->base ? "baseline" : "signatures");
		return;
	}
	/* a signature is usable when it predicts a rise of some line of this block */
	for (size_t i = 0; i < d->n && !have_sig; i++)
		have_sig = d->line[i].own_sp[NS - 1] + d->line[i].leak_sp[NS - 1] +
			   d->line[i].own_cr[NS - 1] + d->line[i].leak_cr[NS - 1] > 0;
	/* Without signatures only the free rises can be fitted: scan (0, 0) alone. */
	const int ns = have_sig ? NS : 1;

	for (int a = 0; a < ns; a++)
		for (int b = 0; b < ns; b++) {
			double c = 0;

			for (size_t i = 0; i < d->n; i++)
				c += miss(&d->line[i], a, b, 0);
			d->chi[a][b] = c;
			if (c < chi_best) {
				chi_best = c;
				a_best = a;
				b_best = b;
			}
			if (a == 0 && c < chi_no_planet) {
				chi_no_planet = c;
				b_no_planet = b;
			}
			if (b == 0 && c < chi_no_sun) {
				chi_no_sun = c;
				a_no_sun = a;
			}
		}
	out->status = GW_DIAG_DIAGNOSED;
	ring_gain = ring_fit(d, a_best, b_best, &ring_rise);
	out->z[GW_DGROUP_PLANET] = sqrt(fmax(chi_no_planet - chi_best, 0));
	out->z[GW_DGROUP_SUN] = sqrt(fmax(chi_no_sun - chi_best, 0));
	out->z[GW_DGROUP_RING] = sqrt(fmax(ring_gain, 0));
	if (!have_sig)
		for (int g = 0; g < 2; g++) {
			const enum gw_dgroup grp = g ? GW_DGROUP_PLANET : GW_DGROUP_SUN;
			double rise;

			out->z[grp] = sqrt(fmax(group_rise(d, grp, &rise), 0));
		}
	out->score = 0;
	for (int g = 0; g < GW_DGROUP_COUNT; g++) {
		const double z = out->z[g];
		const enum gw_dgroup grp = (enum gw_dgroup)g;
		struct gw_diag_fault *f;
		double without = 0;

		out->score = fmax(out->score, z);
		if (!(z >= list_z))
			continue;
		f = &out->fault[out->n_faults++];
		f->component = grp;
		f->planet = 0;
		f->z = z;
		f->severity = f->severity_low = f->severity_high = NAN;
		f->kind = "local";
		f->rise_db = median_rise(d, grp);
		/* the misfit the best explanation without this component leaves */
		if (have_sig && grp == GW_DGROUP_PLANET)
			without = chi_no_planet;
		else if (have_sig && grp == GW_DGROUP_SUN)
			without = chi_no_sun;
		else
			for (size_t i = 0; i < d->n; i++)
				if (d->line[i].f->group == grp)
					without += have_sig ? miss(&d->line[i], a_best, b_best, 0) :
						   huber(d->line[i].d / d->line[i].s);
		if (have_sig && grp != GW_DGROUP_RING) {
			const bool planet = grp == GW_DGROUP_PLANET;

			f->kind = planet ? "spall" : "crack";
			severity_interval(d, planet, planet ? a_best : b_best, f);
			if (planet)
				evidence(d, f, 0, b_no_planet, a_best, b_best, 0);
			else
				evidence(d, f, a_no_sun, 0, a_best, b_best, 0);
		} else if (grp == GW_DGROUP_RING && have_sig) {
			evidence(d, f, a_best, b_best, a_best, b_best, ring_rise);
		} else {
			/* a free rise: the evidence is the group's most raised lines */
			evidence_rise(d, f);
		}
		f->confidence = without > 0 ? fmin(fmax(z * z / without, 0), 1) : 0;
		f->confidence *= 1 - exp(-z * z / (2 * d->o.alert_z * d->o.alert_z));
		if (isfinite(f->severity) && f->severity >= d->o.danger_severity) {
			out->severe[grp] = true;
			out->score = fmax(out->score, d->o.danger_z);
		}
	}
}

static json_t *num_or_null(double x)
{
	return isfinite(x) ? json_real(x) : json_null();
}

json_t *gw_diag_fault_json(const struct gw_diag_fault *f)
{
	json_t *ev = json_array(), *o;

	for (size_t e = 0; ev && e < f->n_evidence; e++)
		json_array_append_new(ev, json_pack("{s:s, s:o, s:o}", "feature",
			f->evidence[e].feature, "order", num_or_null(f->evidence[e].order),
			"db_over_baseline", num_or_null(f->evidence[e].db_over_baseline)));
	o = json_pack("{s:s, s:s, s:o, s:o, s:o, s:o, s:o, s:o, s:o}", "component",
		      gw_dgroup_name(f->component), "kind", f->kind, "severity",
		      num_or_null(f->severity), "severity_low", num_or_null(f->severity_low),
		      "severity_high", num_or_null(f->severity_high), "rise_db",
		      num_or_null(f->rise_db), "confidence", num_or_null(f->confidence), "z",
		      num_or_null(f->z), "evidence", ev ? ev : json_array());
	if (o && f->planet > 0)
		json_object_set_new(o, "planet", json_integer(f->planet));
	return o;
}

static double num_of(const json_t *o, const char *key)
{
	const json_t *v = json_object_get(o, key);

	return json_is_number(v) ? json_number_value(v) : NAN;
}

int gw_diag_fault_from_json(const json_t *o, struct gw_diag_fault *f)
{
	static const char *const kinds[] = { "spall", "crack", "local" };
	const char *c = json_string_value(json_object_get(o, "component"));
	const char *k = json_string_value(json_object_get(o, "kind"));
	int g;

	memset(f, 0, sizeof *f);
	for (g = 0; c && g < GW_DGROUP_COUNT; g++)
		if (strcmp(c, gw_dgroup_name((enum gw_dgroup)g)) == 0)
			break;
	if (!c || g == GW_DGROUP_COUNT || !k)
		return -EINVAL;
	f->component = (enum gw_dgroup)g;
	f->kind = "local";
	for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++)
		if (strcmp(k, kinds[i]) == 0)
			f->kind = kinds[i];
	f->severity = num_of(o, "severity");
	f->severity_low = num_of(o, "severity_low");
	f->severity_high = num_of(o, "severity_high");
	f->rise_db = num_of(o, "rise_db");
	f->confidence = num_of(o, "confidence");
	f->z = num_of(o, "z");
	if (json_is_integer(json_object_get(o, "planet")))
		f->planet = (int)json_integer_value(json_object_get(o, "planet"));
	return 0;
}

json_t *gw_diag_faults_json(const struct gw_diag_result *r)
{
	json_t *a = json_array();

	for (size_t i = 0; a && i < r->n_faults; i++)
		json_array_append_new(a, gw_diag_fault_json(&r->fault[i]));
	return a;
}

void gw_diag_fault_text(const struct gw_diag_fault *f, char *out, size_t size)
{
	char hi[24] = "";
	const double conf = isfinite(f->confidence) ? f->confidence : 0;

	if (isfinite(f->severity_high))
		snprintf(hi, sizeof hi, "%.3g", f->severity_high);
	if (isfinite(f->severity))
		snprintf(out, size, "%s %s sev %.3g [%.3g-%s] conf %.2f", gw_dgroup_name(f->component),
			 f->kind, f->severity, isfinite(f->severity_low) ? f->severity_low : 0, hi,
			 conf);
	else
		snprintf(out, size, "%s %s sev unknown (+%.1f dB) conf %.2f",
			 gw_dgroup_name(f->component), f->kind, isfinite(f->rise_db) ? f->rise_db : 0,
			 conf);
}

json_t *gw_diag_status_json(const struct gw_diag_result *r)
{
	json_t *z = json_object(), *sf = json_array();

	for (int g = 0; z && g < GW_DGROUP_COUNT; g++)
		json_object_set_new(z, gw_dgroup_name((enum gw_dgroup)g), num_or_null(r->z[g]));
	for (size_t i = 0; sf && i < r->n_sensor_faults; i++)
		json_array_append_new(sf, json_pack("{s:s, s:s}", "sensor", r->sensor_fault[i].sensor,
						     "kind", r->sensor_fault[i].kind));
	return json_pack("{s:s, s:s, s:s, s:o, s:o, s:o, s:I, s:o}", "status",
			 gw_diag_status_name(r->status), "reason", r->reason, "reference",
			 r->reference, "rpm", num_or_null(r->rpm), "z", z ? z : json_object(), "score",
			 num_or_null(r->score), "lines", (json_int_t)r->n_lines, "sensor_faults",
			 sf ? sf : json_array());
}
