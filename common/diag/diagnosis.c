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

struct line {
	const struct gw_dfeat *f;
	double d, s;             /* deviation and spread, dB */
	double c_pow;            /* reference level as a power ratio */
	double e_sp[NS], e_cr[NS]; /* excess power of spall / crack at each scanned severity */
};

struct gw_diag {
	struct gw_diagnosis_cfg o;
	double full_scale_v;
	const struct gw_baseline *base;
	struct gw_baseline_ref ref;     /* the baseline's reference at the block's speed */
	char learned[96];               /* the speeds the baseline has learned */
	const struct gw_signatures *sig;
	double sev[NS];
	double chi[NS][NS];
	struct line line[GW_DFEAT_MAX];
	size_t n;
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
	*out = d;
	return 0;
}

void gw_diag_free(struct gw_diag *d)
{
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

/* The median level of sensor s's lines in the block: its noise floor. */
static double block_floor_db(const struct gw_dvec *v, int sensor)
{
	double xs[GW_DFEAT_MAX];
	size_t n = 0;

	for (size_t i = 0; i < v->n; i++)
		if (v->f[i].sensor == sensor)
			xs[n++] = v->f[i].db;
	if (!n)
		return -300;
	qsort(xs, n, sizeof *xs, cmp_double);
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

/* Fill the line table: references, deviations and the signatures' excess powers. */
static void prepare(struct gw_diag *d, const struct gw_dvec *v)
{
	const struct gw_sig_run *h = NULL, *sp[MAX_GRID], *cr[MAX_GRID];
	size_t n_sp = 0, n_cr = 0;
	double op_rpm, op_load;
	double floor_db[GW_MAX_SENSORS];

	if (d->sig && gw_sig_nearest_op(d->sig, v->rpm_mean, NAN, &op_rpm, &op_load) == 0) {
		const struct gw_sig_run *hh[1];

		if (gw_sig_runs_at(d->sig, GW_SIG_HEALTHY, op_rpm, op_load, hh, 1) == 1)
			h = hh[0];
		n_sp = gw_sig_runs_at(d->sig, GW_SIG_SPALL, op_rpm, op_load, sp, MAX_GRID);
		n_cr = gw_sig_runs_at(d->sig, GW_SIG_CRACK, op_rpm, op_load, cr, MAX_GRID);
	}
	for (size_t s = 0; s < v->n_sensors && !d->base; s++)
		floor_db[s] = block_floor_db(v, (int)s);
	d->n = 0;
	for (size_t i = 0; i < v->n; i++) {
		const struct gw_dfeat *f = &v->f[i];
		const int k = d->sig ? gw_sig_key_index(d->sig, gw_dfeat_key(f)) : -1;
		struct line *l = &d->line[d->n];
		double c, s;

		if (d->base) {
			if (gw_baseline_ref_lookup(d->base, &d->ref, f->name, &c, &s) < 0)
				continue;
		} else {
			if (!h || k < 0 || !isfinite(h->db[k]))
				continue;
			c = 10 * log10(pow_of_db(h->db[k]) + pow_of_db(floor_db[f->sensor]));
			s = d->o.model_spread_db;
		}
		l->f = f;
		l->d = f->db - c;
		l->s = fmax(s, d->o.spread_floor_db);
		l->c_pow = pow_of_db(c);
		for (int pass = 0; pass < 2; pass++) {
			const struct gw_sig_run *const *runs = pass ? cr : sp;
			const size_t nr = pass ? n_cr : n_sp;
			double gs[MAX_GRID], ge[MAX_GRID];
			size_t ng = 0;
			double *e = pass ? l->e_cr : l->e_sp;

			for (size_t g = 0; k >= 0 && h && g < nr; g++) {
				const double x = runs[g]->db[k], hx = h->db[k];

				if (!isfinite(x) || !isfinite(hx))
					continue;
				gs[ng] = pass ? runs[g]->crack_severity : runs[g]->spall_severity;
				ge[ng] = fmax(pow_of_db(x) - pow_of_db(hx), 0);
				if (gs[ng] > 0)
					ng++;
			}
			for (int j = 0; j < NS; j++)
				e[j] = excess_at(gs, ge, ng, d->sev[j]);
		}
		d->n++;
	}
}

static double pred(const struct line *l, int a, int b)
{
	return 10 * log10((l->c_pow + l->e_sp[a] + l->e_cr[b]) / l->c_pow);
}

/* Best common rise of the ring lines over the prediction at (a, b): misfit removed. */
static double ring_fit(const struct gw_diag *d, int a, int b, double *rise_db)
{
	double base = 0, best = 0;

	*rise_db = 0;
	for (size_t i = 0; i < d->n; i++)
		if (d->line[i].f->group == GW_DGROUP_RING)
			base += huber((d->line[i].d - pred(&d->line[i], a, b)) / d->line[i].s);
	best = base;
	for (int step = 1; step <= RING_STEPS; step++) {
		const double r = step * RING_STEP_DB;
		double c = 0;

		for (size_t i = 0; i < d->n; i++)
			if (d->line[i].f->group == GW_DGROUP_RING)
				c += huber((d->line[i].d - pred(&d->line[i], a, b) - r) / d->line[i].s);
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
	double gain[GW_DIAG_MAX_EVIDENCE];

	f->n_evidence = 0;
	for (size_t i = 0; i < d->n; i++) {
		const struct line *l = &d->line[i];
		const double rise = f->component == GW_DGROUP_RING && l->f->group == GW_DGROUP_RING ?
				    ring_rise : 0;
		const double g = huber((l->d - pred(l, a0, b0)) / l->s) -
				 huber((l->d - pred(l, a1, b1) - rise) / l->s);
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

void gw_diag_block(struct gw_diag *d, const struct gw_dvec *v, struct gw_diag_result *out)
{
	int a_best = 0, b_best = 0, b_no_planet = 0, a_no_sun = 0;
	double chi_best = INFINITY, chi_no_planet = INFINITY, chi_no_sun = INFINITY, chi_null;
	double ring_rise, ring_gain, explained;
	const double list_z = d->o.alert_z;
	const bool have_sig = d->sig != NULL;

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
		gw_baseline_ref_at(d->base, v->rpm_mean, &d->ref);
		if (!d->ref.learned) {
			const struct gw_baseline_bin_info *b = &d->ref.bin;

			out->status = GW_DIAG_NOT_LEARNED;
			snprintf(out->reason, sizeof out->reason, "not learned at this speed: %.0f "
				 "rpm, bin %.0f-%.0f rpm has %zu of the %d blocks needed (learned: "
				 "%s)", v->rpm_mean, b->rpm_lo, b->rpm_hi, b->blocks,
				 GW_BASELINE_MIN_BLOCKS, d->learned);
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
	/* Without signatures only the free rises can be fitted: scan (0, 0) alone. */
	const int ns = have_sig ? NS : 1;

	for (int a = 0; a < ns; a++)
		for (int b = 0; b < ns; b++) {
			double c = 0;

			for (size_t i = 0; i < d->n; i++)
				c += huber((d->line[i].d - pred(&d->line[i], a, b)) / d->line[i].s);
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
	chi_null = d->chi[0][0];
	out->status = GW_DIAG_DIAGNOSED;
	ring_gain = ring_fit(d, a_best, b_best, &ring_rise);
	out->z[GW_DGROUP_PLANET] = sqrt(fmax(chi_no_planet - chi_best, 0));
	out->z[GW_DGROUP_SUN] = sqrt(fmax(chi_no_sun - chi_best, 0));
	out->z[GW_DGROUP_RING] = sqrt(fmax(ring_gain, 0));
	if (!have_sig) {
		/* free rises per family, each against the null */
		for (int g = 0; g < 2; g++) {
			double base = 0, best;
			const enum gw_dgroup grp = g ? GW_DGROUP_PLANET : GW_DGROUP_SUN;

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
				best = fmin(best, c);
			}
			out->z[grp] = sqrt(fmax(base - best, 0));
		}
	}
	explained = chi_null > 0 ? (chi_null - chi_best + ring_gain) / chi_null : 0;
	explained = fmin(fmax(explained, 0), 1);
	out->score = 0;
	for (int g = 0; g < GW_DGROUP_COUNT; g++) {
		const double z = out->z[g];
		struct gw_diag_fault *f;

		out->score = fmax(out->score, z);
		if (!(z >= list_z))
			continue;
		f = &out->fault[out->n_faults++];
		f->component = (enum gw_dgroup)g;
		f->planet = 0;
		f->z = z;
		f->confidence = (1 - exp(-z * z / (2 * d->o.alert_z * d->o.alert_z))) * explained;
		f->severity = NAN;
		f->kind = "local";
		if (have_sig && g == GW_DGROUP_PLANET) {
			f->kind = "spall";
			f->severity = d->sev[a_best];
			evidence(d, f, 0, b_no_planet, a_best, b_best, 0);
		} else if (have_sig && g == GW_DGROUP_SUN) {
			f->kind = "crack";
			f->severity = d->sev[b_best];
			evidence(d, f, a_no_sun, 0, a_best, b_best, 0);
		} else if (g == GW_DGROUP_RING) {
			evidence(d, f, a_best, b_best, a_best, b_best, ring_rise);
		} else {
			evidence(d, f, 0, 0, 0, 0, 0);
			/* free rise: evidence is simply the group's most raised lines */
			size_t m = 0;

			for (size_t i = 0; i < d->n && m < GW_DIAG_MAX_EVIDENCE; i++)
				if (d->line[i].f->group == (enum gw_dgroup)g && d->line[i].d / d->line[i].s > 3) {
					snprintf(f->evidence[m].feature, sizeof f->evidence[m].feature, "%s",
						 d->line[i].f->name);
					f->evidence[m].order = d->line[i].f->order;
					f->evidence[m++].db_over_baseline = d->line[i].d;
				}
			f->n_evidence = m;
		}
		if (isfinite(f->severity) && f->severity >= d->o.danger_severity) {
			out->severe[g] = true;
			out->score = fmax(out->score, d->o.danger_z);
		}
	}
}

static json_t *num_or_null(double x)
{
	return isfinite(x) ? json_real(x) : json_null();
}

json_t *gw_diag_faults_json(const struct gw_diag_result *r)
{
	json_t *a = json_array();

	for (size_t i = 0; a && i < r->n_faults; i++) {
		const struct gw_diag_fault *f = &r->fault[i];
		json_t *ev = json_array(), *o;

		for (size_t e = 0; ev && e < f->n_evidence; e++)
			json_array_append_new(ev, json_pack("{s:s, s:f, s:f}", "feature",
				f->evidence[e].feature, "order", f->evidence[e].order,
				"db_over_baseline", f->evidence[e].db_over_baseline));
		o = json_pack("{s:s, s:s, s:o, s:f, s:f, s:o}", "component",
			      gw_dgroup_name(f->component), "kind", f->kind, "severity",
			      num_or_null(f->severity), "confidence", f->confidence, "z", f->z,
			      "evidence", ev ? ev : json_array());
		if (o && f->planet > 0)
			json_object_set_new(o, "planet", json_integer(f->planet));
		json_array_append_new(a, o);
	}
	return a;
}

json_t *gw_diag_status_json(const struct gw_diag_result *r)
{
	json_t *z = json_object(), *sf = json_array();

	for (int g = 0; z && g < GW_DGROUP_COUNT; g++)
		json_object_set_new(z, gw_dgroup_name((enum gw_dgroup)g), num_or_null(r->z[g]));
	for (size_t i = 0; sf && i < r->n_sensor_faults; i++)
		json_array_append_new(sf, json_pack("{s:s, s:s}", "sensor", r->sensor_fault[i].sensor,
						     "kind", r->sensor_fault[i].kind));
	return json_pack("{s:s, s:s, s:s, s:f, s:o, s:o, s:I, s:o}", "status",
			 gw_diag_status_name(r->status), "reason", r->reason, "reference",
			 r->reference, "rpm", r->rpm, "z", z ? z : json_object(), "score",
			 num_or_null(r->score), "lines", (json_int_t)r->n_lines, "sensor_faults",
			 sf ? sf : json_array());
}
