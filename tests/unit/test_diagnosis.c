/* Diagnosis on synthetic feature vectors with known answers: which component, severity by
 * interpolation, gating, sensor faults, a speed the baseline has not learned, model-only
 * reference; and the one-family-only rule of the diagnostic features. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "conf/config.h"
#include "diag/baseline.h"
#include "diag/dfeat.h"
#include "diag/diagnosis.h"
#include "diag/signature.h"

#define N_PER_GROUP 6
#define FLOOR_DB (-40.0)
/* the signature: a fault of severity s adds excess power E s^2 to each line of its family,
 * E = 10^(EXCESS_DB / 10) at s = 1 (line amplitude proportional to severity) */
#define EXCESS_DB (-10.0)
#define MODEL_HEALTHY_DB (-90.0)

static void add_feat(struct gw_dvec *v, int sensor, enum gw_dgroup g, int i, double db)
{
	struct gw_dfeat *f = &v->f[v->n++];

	memset(f, 0, sizeof *f);
	snprintf(f->name, sizeof f->name, "s%d.", sensor);
	f->key_at = (unsigned)strlen(f->name);
	snprintf(f->name + f->key_at, sizeof f->name - f->key_at, "%s.m1k%+d", gw_dgroup_name(g),
		 i + 1);
	f->sensor = sensor;
	f->group = g;
	f->order = 65 + (g + 1) * 0.1 * (i + 1);
	f->db = db;
}

/* Two sensors, N_PER_GROUP lines per group: each line at floor + the power of a spall of
 * severity sp and a crack of severity cr per the synthetic signature; jitter_db alternates
 * in sign from line to line (a deterministic "noise"). */
static void make_vec(struct gw_dvec *v, double rpm, double floor_db, double sp, double cr,
		     double jitter_db)
{
	const double e = pow(10, EXCESS_DB / 10);

	memset(v, 0, sizeof *v);
	v->rpm_mean = v->rpm_min = v->rpm_max = rpm;
	/* lines 0.1 order apart are 48 bins apart and on their bins: no leakage between them */
	v->bins_per_order = 480;
	v->t_end_s = 16;
	v->n_sensors = 2;
	for (int s = 0; s < 2; s++) {
		snprintf(v->sensor[s].name, sizeof v->sensor[s].name, "s%d", s);
		v->sensor[s].std_g = 5;
		v->sensor[s].peak_v = 1;
		v->sensor[s].has_tsa = true;
		for (int g = 0; g < GW_DGROUP_COUNT; g++)
			for (int i = 0; i < N_PER_GROUP; i++) {
				double p = pow(10, floor_db / 10);

				if (g == GW_DGROUP_PLANET)
					p += e * sp * sp;
				if (g == GW_DGROUP_SUN)
					p += e * cr * cr;
				add_feat(v, s, (enum gw_dgroup)g, i,
					 10 * log10(p) + ((i + s) % 2 ? jitter_db : -jitter_db));
			}
	}
}

/* The signature lines of a feature vector: mean power over its sensors per key. */
static void block_of_vec(const struct gw_dvec *v, struct gw_sig_block *b)
{
	size_t cnt[GW_SIG_BLOCK_MAX] = { 0 };

	b->n = 0;
	for (size_t i = 0; i < v->n; i++) {
		size_t k;

		for (k = 0; k < b->n; k++)
			if (strcmp(b->line[k].key, gw_dfeat_key(&v->f[i])) == 0)
				break;
		if (k == b->n) {
			snprintf(b->line[k].key, sizeof b->line[k].key, "%s", gw_dfeat_key(&v->f[i]));
			b->line[k].order = v->f[i].order;
			b->line[k].pow = 0;
			b->n++;
		}
		b->line[k].pow += pow(10, v->f[i].db / 10);
		cnt[k]++;
	}
	for (size_t k = 0; k < b->n; k++)
		b->line[k].pow /= (double)cnt[k];
}

static struct gw_signatures *make_sig(void)
{
	struct gw_gearbox gb;
	struct gw_signatures *sig = NULL;
	struct gw_dvec *v = malloc(sizeof *v);
	struct gw_sig_block *b = malloc(sizeof *b);
	static const double sev[] = { 0.25, 0.5, 1 };

	gw_gearbox_default(&gb);
	assert_non_null(v);
	assert_non_null(b);
	assert_int_equal(gw_sig_new(&gb, &sig), 0);
	make_vec(v, 890, MODEL_HEALTHY_DB, 0, 0, 0);
	block_of_vec(v, b);
	assert_int_equal(gw_sig_add_run(sig, GW_SIG_HEALTHY, 0, 0, 890, 600, b, 1), 0);
	for (int i = 0; i < 3; i++) {
		make_vec(v, 890, MODEL_HEALTHY_DB, sev[i], 0, 0);
		block_of_vec(v, b);
		assert_int_equal(gw_sig_add_run(sig, GW_SIG_SPALL, sev[i], 0, 890, 600, b, 1), 0);
		make_vec(v, 890, MODEL_HEALTHY_DB, 0, sev[i], 0);
		block_of_vec(v, b);
		assert_int_equal(gw_sig_add_run(sig, GW_SIG_CRACK, 0, sev[i], 890, 600, b, 1), 0);
	}
	assert_int_equal(gw_sig_finish(sig), 0);
	free(v);
	free(b);
	return sig;
}

/* Ten healthy blocks alternating +/-1 dB around the floor: median FLOOR_DB, MAD 1 dB. */
static struct gw_baseline *make_baseline(void)
{
	struct gw_gearbox gb;
	struct gw_baseline_learner *l = NULL;
	struct gw_baseline *h = NULL;
	struct gw_dvec *v = malloc(sizeof *v);

	gw_gearbox_default(&gb);
	assert_non_null(v);
	assert_int_equal(gw_baseline_learner_new(&gb, 100, &l), 0);
	for (int b = 0; b < 10; b++) {
		make_vec(v, 890, FLOOR_DB, 0, 0, b % 2 ? 1 : -1);
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
	}
	assert_int_equal(gw_baseline_learner_finish(l, &h), 0);
	gw_baseline_learner_free(l);
	free(v);
	return h;
}

struct fixture {
	struct gw_config cfg;
	struct gw_signatures *sig;
	struct gw_baseline *base;
	struct gw_diag *d;
	struct gw_dvec v;
	struct gw_diag_result r;
};

static int setup(void **state)
{
	struct fixture *f = calloc(1, sizeof *f);
	char err[GW_ERR_MAX];

	if (!f)
		return -1;
	gw_config_defaults(&f->cfg);
	f->sig = make_sig();
	f->base = make_baseline();
	if (gw_diag_new(&f->cfg.diagnosis, INFINITY, f->base, f->sig, &f->d, err) < 0)
		return -1;
	*state = f;
	return 0;
}

static int teardown(void **state)
{
	struct fixture *f = *state;

	gw_diag_free(f->d);
	gw_sig_free(f->sig);
	gw_baseline_free(f->base);
	free(f);
	return 0;
}

static const struct gw_diag_fault *find(const struct gw_diag_result *r, enum gw_dgroup g)
{
	for (size_t i = 0; i < r->n_faults; i++)
		if (r->fault[i].component == g)
			return &r->fault[i];
	return NULL;
}

static void test_baseline_is_ok(void **state)
{
	struct fixture *f = *state;

	make_vec(&f->v, 890, FLOOR_DB, 0, 0, 1);
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_DIAGNOSED);
	assert_string_equal(f->r.reference, "baseline");
	assert_int_equal(f->r.n_lines, 2 * 3 * N_PER_GROUP);
	assert_int_equal(f->r.n_faults, 0);
	for (int g = 0; g < GW_DGROUP_COUNT; g++)
		assert_true(f->r.z[g] < 1);
	assert_true(f->r.score < f->cfg.diagnosis.alert_z);
}

/* A spall of severity 0.4 (between grid points): planet, spall, severity within one scan
 * step (x 1.15), sun untouched, evidence = planet lines above the baseline. */
static void test_spall(void **state)
{
	struct fixture *f = *state;
	const struct gw_diag_fault *p;

	make_vec(&f->v, 890, FLOOR_DB, 0.4, 0, 1);
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.n_faults, 1);
	p = find(&f->r, GW_DGROUP_PLANET);
	assert_non_null(p);
	assert_string_equal(p->kind, "spall");
	assert_int_equal(p->planet, 0);
	assert_true(p->severity > 0.4 / 1.15 && p->severity < 0.4 * 1.15);
	assert_true(p->z > 20);
	assert_true(p->confidence > 0.9 && p->confidence <= 1);
	assert_true(f->r.z[GW_DGROUP_SUN] < 1);
	assert_int_equal(p->n_evidence, GW_DIAG_MAX_EVIDENCE);
	for (size_t e = 0; e < p->n_evidence; e++) {
		assert_non_null(strstr(p->evidence[e].feature, ".planet."));
		/* 10 log10(1e-4 + 0.1 * 0.16) - (-40) = 22.1 dB, +/- the 1 dB jitter */
		assert_true(fabs(p->evidence[e].db_over_baseline - 22.1) < 1.2);
	}
}

static void test_crack(void **state)
{
	struct fixture *f = *state;
	const struct gw_diag_fault *s;

	make_vec(&f->v, 890, FLOOR_DB, 0, 0.1, 1);
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.n_faults, 1);
	s = find(&f->r, GW_DGROUP_SUN);
	assert_non_null(s);
	assert_string_equal(s->kind, "crack");
	assert_true(s->severity > 0.1 / 1.15 && s->severity < 0.1 * 1.15);
	assert_true(f->r.z[GW_DGROUP_PLANET] < 1);
}

static void test_both(void **state)
{
	struct fixture *f = *state;
	const struct gw_diag_fault *p, *s;

	make_vec(&f->v, 890, FLOOR_DB, 0.2, 0.6, 1);
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.n_faults, 2);
	p = find(&f->r, GW_DGROUP_PLANET);
	s = find(&f->r, GW_DGROUP_SUN);
	assert_non_null(p);
	assert_non_null(s);
	assert_true(p->severity > 0.2 / 1.15 && p->severity < 0.2 * 1.15);
	assert_true(s->severity > 0.6 / 1.15 && s->severity < 0.6 * 1.15);
	/* 0.6 >= danger_severity 0.5: the sun is severe (danger once the alarm state has it at
	 * alert), the planet at 0.2 is not; the score is lifted to danger */
	assert_true(f->r.severe[GW_DGROUP_SUN]);
	assert_false(f->r.severe[GW_DGROUP_PLANET]);
	assert_false(f->r.severe[GW_DGROUP_RING]);
	assert_true(f->r.score >= f->cfg.diagnosis.danger_z);
}

/* A common rise of the ring lines only: a ring fault, severity unknown. */
static void test_ring(void **state)
{
	struct fixture *f = *state;
	const struct gw_diag_fault *r;

	make_vec(&f->v, 890, FLOOR_DB, 0, 0, 1);
	for (size_t i = 0; i < f->v.n; i++)
		if (f->v.f[i].group == GW_DGROUP_RING)
			f->v.f[i].db += 15;
	gw_diag_block(f->d, &f->v, &f->r);
	r = find(&f->r, GW_DGROUP_RING);
	assert_non_null(r);
	assert_int_equal(f->r.n_faults, 1);
	assert_string_equal(r->kind, "local");
	assert_true(isnan(r->severity));
}

static void test_gating(void **state)
{
	struct fixture *f = *state;

	make_vec(&f->v, 150, FLOOR_DB, 1, 1, 0);
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_GATED);
	assert_non_null(strstr(f->r.reason, "min_rpm"));
	assert_int_equal(f->r.n_faults, 0);
	assert_true(isnan(f->r.score));
	/* not diagnosed: NAN per component, which the alarm state leaves alone */
	for (int g = 0; g < GW_DGROUP_COUNT; g++)
		assert_true(isnan(f->r.z[g]) && !f->r.severe[g]);

	make_vec(&f->v, 890, FLOOR_DB, 1, 1, 0);
	f->v.rpm_per_s = 500;
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_GATED);
	assert_non_null(strstr(f->r.reason, "max_rpm_per_s"));
	assert_true(isnan(f->r.score));
}

/* A flat sensor is a sensor fault, never a gear fault, even with raised lines. */
static void test_flat_sensor(void **state)
{
	struct fixture *f = *state;

	make_vec(&f->v, 890, FLOOR_DB, 1, 0, 0);
	f->v.sensor[1].std_g = 0;
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_SENSOR_FAULT);
	assert_int_equal(f->r.n_sensor_faults, 1);
	assert_string_equal(f->r.sensor_fault[0].sensor, "s1");
	assert_string_equal(f->r.sensor_fault[0].kind, "flat_line");
	assert_int_equal(f->r.n_faults, 0);
	assert_true(isnan(f->r.score));

	gw_diag_no_tacho(12, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_SENSOR_FAULT);
	assert_string_equal(f->r.sensor_fault[0].kind, "no_tacho");
	assert_int_equal(f->r.n_faults, 0);
}

/* Without a baseline: the model's healthy level over the block's own floor, spread
 * model_spread_db; a spall is still found and the result says "model". */
static void test_model_reference(void **state)
{
	struct fixture *f = *state;
	struct gw_diag *d = NULL;
	char err[GW_ERR_MAX];

	assert_int_equal(gw_diag_new(&f->cfg.diagnosis, INFINITY, NULL, NULL, &d, err), -EINVAL);
	assert_non_null(strstr(err, "baseline"));
	assert_int_equal(gw_diag_new(&f->cfg.diagnosis, INFINITY, NULL, f->sig, &d, err), 0);
	assert_string_equal(gw_diag_reference(d), "model");
	make_vec(&f->v, 890, FLOOR_DB, 0, 0, 1);
	gw_diag_block(d, &f->v, &f->r);
	assert_string_equal(f->r.reference, "model");
	assert_int_equal(f->r.n_faults, 0);
	make_vec(&f->v, 890, FLOOR_DB, 0.5, 0, 1);
	/* the floor is the median of the block's lines: keep most lines at the floor */
	gw_diag_block(d, &f->v, &f->r);
	assert_non_null(find(&f->r, GW_DGROUP_PLANET));
	assert_null(find(&f->r, GW_DGROUP_SUN));
	gw_diag_free(d);
}

/* A block at a speed the baseline has not learned (it knows 800-900 rpm only): status
 * not_learned with the bin in the reason, no faults, score NaN, so the alarm state never
 * moves: healthy or with raised lines, never compared with 800-900 or all speeds. The
 * model-only diagnosis has no such status. */
static void test_not_learned(void **state)
{
	struct fixture *f = *state;
	struct gw_alarmstate_opts ao;
	struct gw_alarmstate *as = NULL;
	struct gw_diag *d = NULL;
	char err[GW_ERR_MAX];
	json_t *o;

	gw_diagnosis_alarm_opts(&f->cfg.diagnosis, &ao);
	assert_int_equal(gw_alarmstate_new(&ao, &as), 0);
	for (int i = 0; i < 6; i++) {
		/* healthy at 450 rpm, then a spall that would be danger at 890 */
		make_vec(&f->v, 450, FLOOR_DB, i < 3 ? 0 : 1, 0, 1);
		gw_diag_block(f->d, &f->v, &f->r);
		assert_int_equal(f->r.status, GW_DIAG_NOT_LEARNED);
		assert_string_equal(gw_diag_status_name(f->r.status), "not_learned");
		assert_string_equal(f->r.reason, "not learned at this speed: 450 rpm, 480-revolution "
				    "blocks: bin 400-500 rpm has 0 of the 3 blocks needed (learned: "
				    "800-900 rpm at 480 revs)");
		assert_int_equal(f->r.n_faults, 0);
		assert_int_equal(f->r.n_lines, 0);
		assert_true(isnan(f->r.score));
		for (int g = 0; g < GW_DGROUP_COUNT; g++)
			assert_true(isnan(f->r.z[g]));
		assert_false(gw_alarmstate_update(as, &(struct gw_alarmstate_block){ 16.0 * i,
			16.0 * (i + 1), f->r.z, f->r.severe }));
		assert_int_equal(gw_alarmstate_state(as), GW_LEVEL_OK);
		assert_true(gw_alarmstate_quiet(as));
	}
	o = gw_diag_status_json(&f->r);
	assert_string_equal(json_string_value(json_object_get(o, "status")), "not_learned");
	assert_non_null(strstr(json_string_value(json_object_get(o, "reason")), "400-500 rpm"));
	assert_true(json_is_null(json_object_get(o, "score")));
	json_decref(o);
	/* at the learned speed but a length the baseline has not seen: not learned either */
	make_vec(&f->v, 890, FLOOR_DB, 1, 0, 1);
	f->v.bins_per_order = 16;
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_NOT_LEARNED);
	assert_string_equal(f->r.reason, "not learned at this speed: 890 rpm, 16-revolution "
			    "blocks: bin 800-900 rpm has 0 of the 3 blocks needed (learned: "
			    "800-900 rpm at 480 revs)");
	assert_int_equal(f->r.n_faults, 0);
	/* the same spall at the learned speed is found: the status is the speed's, not the data's */
	make_vec(&f->v, 890, FLOOR_DB, 1, 0, 1);
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_DIAGNOSED);
	assert_non_null(find(&f->r, GW_DGROUP_PLANET));
	/* below min_rpm it is gated first, whatever the baseline knows */
	make_vec(&f->v, 150, FLOOR_DB, 0, 0, 1);
	gw_diag_block(f->d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_GATED);
	/* with the model's signatures only, 450 rpm is diagnosed (nearest grid speed) */
	assert_int_equal(gw_diag_new(&f->cfg.diagnosis, INFINITY, NULL, f->sig, &d, err), 0);
	make_vec(&f->v, 450, FLOOR_DB, 0, 0, 1);
	gw_diag_block(d, &f->v, &f->r);
	assert_int_equal(f->r.status, GW_DIAG_DIAGNOSED);
	gw_diag_free(d);
	gw_alarmstate_free(as);
}

static void test_faults_json(void **state)
{
	struct fixture *f = *state;
	json_t *a, *o;

	make_vec(&f->v, 890, FLOOR_DB, 0.4, 0, 1);
	gw_diag_block(f->d, &f->v, &f->r);
	a = gw_diag_faults_json(&f->r);
	assert_int_equal(json_array_size(a), 1);
	o = json_array_get(a, 0);
	assert_string_equal(json_string_value(json_object_get(o, "component")), "planet");
	assert_string_equal(json_string_value(json_object_get(o, "kind")), "spall");
	assert_null(json_object_get(o, "planet"));  /* unknown: left out */
	assert_true(json_is_number(json_object_get(o, "severity")));
	assert_int_equal(json_array_size(json_object_get(o, "evidence")), GW_DIAG_MAX_EVIDENCE);
	assert_true(json_is_number(json_object_get(json_array_get(json_object_get(o, "evidence"), 0),
						    "db_over_baseline")));
	json_decref(a);
}

/* dfeat: a line the two combs share never becomes a feature; envelope lines do. */
static void test_dfeat_one_family_only(void **state)
{
	struct gw_config cfg;
	struct gw_accel_result acc;
	struct gw_analysis_result r;
	struct gw_dvec *v = malloc(sizeof *v);

	(void)state;
	assert_non_null(v);
	gw_config_defaults(&cfg);
	cfg.n_sensors = 1;
	snprintf(cfg.sensor[0].name, sizeof cfg.sensor[0].name, "ring_a");
	cfg.sensor[0].channel = 0;
	cfg.sensor[0].sensitivity_mv_per_g = 100;
	memset(&acc, 0, sizeof acc);
	memset(&r, 0, sizeof r);
	acc.name = "ring_a";
	acc.has_tsa = true;
	acc.gear.tsa_rms = 2;
	acc.time.rms = 9.80665;      /* 1 g, zero mean */
	acc.time.peak = 2 * 9.80665;
	acc.family[GW_FAMILY_SUN].n_lines = 2;
	acc.family[GW_FAMILY_SUN].line[0] = (struct gw_sideband_line){ .carrier_order = 69.0625,
		.m = 1, .k = 1, .amp = 0.2, .db_re_tsa = -20, .shared = false };
	acc.family[GW_FAMILY_SUN].line[1] = (struct gw_sideband_line){ .carrier_order = 73.125,
		.m = 1, .k = 2, .amp = 0.2, .db_re_tsa = -20, .shared = true };
	acc.family[GW_FAMILY_PLANET].n_lines = 1;
	acc.family[GW_FAMILY_PLANET].line[0] = (struct gw_sideband_line){ .carrier_order = 73.125,
		.m = 1, .k = 3, .amp = 0.2, .db_re_tsa = -20, .shared = true };
	acc.env[0] = (struct gw_env_line){ .what = "sun", .harmonic = 1, .order = 12.1875, .amp = 0.02 };
	r.n_accel = 1;
	r.accel = &acc;
	r.rpm_mean = r.rpm_min = r.rpm_max = 890;
	r.t_start_s = 0;
	r.t_end_s = 16;
	r.ref = GW_SHAFT_CARRIER;
	const struct gw_rig rig = gw_config_rig(&cfg);

	gw_dvec_from_result(&r, &rig, v);
	assert_int_equal(v->n, 2);
	assert_string_equal(v->f[0].name, "ring_a.sun.m1k+1j+0");
	assert_string_equal(gw_dfeat_key(&v->f[0]), "sun.m1k+1j+0");
	assert_int_equal(v->f[0].group, GW_DGROUP_SUN);
	assert_true(fabs(v->f[0].db + 20) < 1e-12);
	assert_string_equal(v->f[1].name, "ring_a.env.sun1");
	assert_true(v->f[1].envelope);
	assert_true(fabs(v->f[1].db - 20 * log10(0.01)) < 1e-9);
	assert_int_equal(gw_dvec_find(v, "ring_a.planet.m1k+3j+0"), -1);
	assert_true(fabs(v->sensor[0].std_g - 1) < 1e-12);
	assert_true(fabs(v->sensor[0].peak_v - 0.2) < 1e-12);   /* 2 g at 100 mV/g */
	free(v);
}

/* The severity interval: where the profile misfit is within 1 of its minimum. Every planet
 * line of a spall of severity s reads floor + E s^2; at severity a the prediction misses by
 * 10 log10((F + E a^2) / (F + E s^2)) dB on each of 12 lines (the baseline learned
 * a deviation of 1 dB from the baseline's median in every learned block: spread 1.4826 dB),
 * so the interval is where 12 (x / 1.4826)^2 <= 1, x that miss in dB: +/-0.43 dB. */
static void test_severity_interval(void **state)
{
	struct fixture *f = *state;
	const struct gw_diag_fault *p;
	const double e = pow(10, EXCESS_DB / 10), fl = pow(10, FLOOR_DB / 10);

	make_vec(&f->v, 890, FLOOR_DB, 0.4, 0, 0);
	gw_diag_block(f->d, &f->v, &f->r);
	p = find(&f->r, GW_DGROUP_PLANET);
	assert_non_null(p);
	assert_true(p->severity_low <= p->severity && p->severity <= p->severity_high);
	assert_true(p->severity_low < 0.4 && 0.4 < p->severity_high);
	/* the ends: a 1 / sqrt(12) dB miss on every line */
	const double lo_db = 10 * log10((fl + e * p->severity_low * p->severity_low) /
					(fl + e * 0.16));
	const double hi_db = 10 * log10((fl + e * p->severity_high * p->severity_high) /
					(fl + e * 0.16));
	double c, spread;

	/* the baseline's spread of a planet line: 1.4826 x the 1 dB deviation of its blocks */
	assert_int_equal(gw_baseline_lookup(f->base, "s0.planet.m1k+1", 890, 480, false, &c, &spread), 0);
	assert_true(fabs(spread - 1.4826) < 1e-3);
	spread = fmax(spread, f->cfg.diagnosis.spread_floor_db);

	assert_true(fabs(fabs(lo_db) - spread / sqrt(12)) < 0.02);
	assert_true(fabs(hi_db - spread / sqrt(12)) < 0.02);
	/* the minimum between scan points: the truth */
	assert_true(fabs(p->severity - 0.4) < 0.004);
	/* a severity beyond the scan: the interval is open above (null in JSON, not NaN) */
	make_vec(&f->v, 890, FLOOR_DB, 3, 0, 0);
	gw_diag_block(f->d, &f->v, &f->r);
	p = find(&f->r, GW_DGROUP_PLANET);
	assert_non_null(p);
	assert_true(isnan(p->severity_high));
	json_t *o = gw_diag_fault_json(p);
	char *txt = json_dumps(o, 0);

	assert_non_null(txt);
	assert_null(strstr(txt, "nan"));
	assert_true(json_is_null(json_object_get(o, "severity_high")));
	free(txt);
	json_decref(o);
}

/* A baseline and no signature: severity unknown (NAN, null in JSON), the evidence a rise in
 * dB over the baseline, and a confidence that still means something. */
static void test_unknown_severity(void **state)
{
	struct fixture *f = *state;
	struct gw_diag *d = NULL;
	const struct gw_diag_fault *p;
	char err[GW_ERR_MAX], text[128];

	assert_int_equal(gw_diag_new(&f->cfg.diagnosis, INFINITY, f->base, NULL, &d, err), 0);
	make_vec(&f->v, 890, FLOOR_DB, 0.4, 0, 1);
	gw_diag_block(d, &f->v, &f->r);
	p = find(&f->r, GW_DGROUP_PLANET);
	assert_non_null(p);
	assert_null(find(&f->r, GW_DGROUP_SUN));
	assert_string_equal(p->kind, "local");
	assert_true(isnan(p->severity) && isnan(p->severity_low) && isnan(p->severity_high));
	/* 10 log10(1e-4 + 0.1 x 0.16) + 40 = 22.1 dB, to the 0.5 dB step of the scan */
	assert_true(fabs(p->rise_db - 22.1) <= 0.5);
	/* all planet lines explained by the rise (the 1 dB jitter aside): near 1 */
	assert_true(p->confidence > 0.9 && p->confidence <= 1);
	json_t *o = gw_diag_fault_json(p);

	assert_true(json_is_null(json_object_get(o, "severity")));
	assert_true(json_is_number(json_object_get(o, "rise_db")));
	assert_true(json_is_number(json_object_get(o, "confidence")));
	struct gw_diag_fault back;

	assert_int_equal(gw_diag_fault_from_json(o, &back), 0);
	gw_diag_fault_text(&back, text, sizeof text);
	assert_non_null(strstr(text, "planet local sev unknown (+2"));
	assert_non_null(strstr(text, " dB) conf "));
	json_decref(o);
	gw_diag_free(d);
}

/* What an analysis reads at a line from its neighbours (gw_sig_weight), by hand: a
 * rectangular reading at a bin takes nothing from a line on another bin and sinc^2 from a
 * line between bins; a Hann reading takes the window's power response. */
static void test_leakage_weights(void **state)
{
	struct gw_gearbox gb;
	struct gw_signatures *sig = NULL;
	struct gw_sig_block *b = calloc(1, sizeof *b);
	static const double orders[] = { 60, 60.125, 60 + 1.0 / 24, 12.1875, 12.3125 };
	static const char *const keys[] = { "sun.m1k-1j+0", "o60.125", "o60.0417", "env.sun1",
					    "env.x" };

	(void)state;
	assert_non_null(b);
	gw_gearbox_default(&gb);
	assert_int_equal(gw_sig_new(&gb, &sig), 0);
	b->n = 5;
	for (int i = 0; i < 5; i++) {
		snprintf(b->line[i].key, sizeof b->line[i].key, "%s", keys[i]);
		b->line[i].order = orders[i];
		b->line[i].pow = 1;
	}
	assert_int_equal(gw_sig_add_run(sig, GW_SIG_HEALTHY, 0, 0, 890, 600, b, 1), 0);
	assert_true(gw_sig_weight(sig, 0, 0, 8, true) == 1);
	/* 8 bins an order: 60.125 is the next bin, on a bin: nothing */
	assert_true(gw_sig_weight(sig, 0, 1, 8, true) == 0);
	/* 60 + 1/24 is 1/3 bin off: sin^2(pi / 3) / (pi / 3)^2 */
	const double x = 1.0 / 3, r = sin(M_PI * x) / (M_PI * x);

	assert_true(fabs(gw_sig_weight(sig, 0, 2, 8, true) - r * r) < 1e-12);
	/* Hann, one bin away: -6 dB in amplitude, a quarter in power */
	assert_true(fabs(gw_sig_weight(sig, 0, 1, 8, false) - 0.25) < 1e-12);
	/* 1/3 bin: sinc(1/3) / (1 - 1/9) */
	const double h = r / (1 - x * x);

	assert_true(fabs(gw_sig_weight(sig, 0, 2, 8, false) - h * h) < 1e-12);
	/* 48 bins an order: 60.125 is 6 bins away, on a zero of Hann's response */
	assert_true(gw_sig_weight(sig, 0, 1, 48, false) < 1e-20);
	/* the envelope is another spectrum: sidebands never reach it */
	assert_true(gw_sig_weight(sig, 3, 0, 8, false) == 0);
	assert_true(fabs(gw_sig_weight(sig, 3, 4, 8, false) - 0.25) < 1e-12); /* one bin */
	gw_sig_free(sig);
	free(b);
}

/* A spall whose strong line sits 1/24 order from a sun line: resolved at 48 bins an order,
 * and read into the sun line at 8 (Hann, between bins). The signature holds the lines, so at
 * either resolution the spall stays a spall and the sun is not called. */
static void test_block_length(void **state)
{
	struct fixture *f = *state;
	struct gw_gearbox gb;
	struct gw_signatures *sig = NULL;
	struct gw_sig_block *b = calloc(1, sizeof *b);
	static const double sev[] = { 0.25, 0.5, 1 };
	const double po = 60 + 1.0 / 24, so = 60 + 1.0 / 16;   /* planet and sun lines */

	assert_non_null(b);
	gw_gearbox_default(&gb);
	assert_int_equal(gw_sig_new(&gb, &sig), 0);
	for (int c = 0; c < 4; c++) {
		const double s = c ? sev[c - 1] : 0;

		b->n = 2 * N_PER_GROUP;
		for (int i = 0; i < N_PER_GROUP; i++) {
			/* the planet line i + its sun neighbour, 10 orders apart from the next pair */
			snprintf(b->line[2 * i].key, GW_SIG_KEY_MAX, "planet.m1k%+dj+0", i + 1);
			b->line[2 * i].order = po + 10 * i;
			b->line[2 * i].pow = pow(10, MODEL_HEALTHY_DB / 10) + 0.1 * s * s;
			snprintf(b->line[2 * i + 1].key, GW_SIG_KEY_MAX, "sun.m1k%+dj+0", i + 1);
			b->line[2 * i + 1].order = so + 10 * i;
			b->line[2 * i + 1].pow = pow(10, MODEL_HEALTHY_DB / 10);
		}
		assert_int_equal(gw_sig_add_run(sig, c ? GW_SIG_SPALL : GW_SIG_HEALTHY, s, 0, 890,
						600, b, 1), 0);
	}
	for (int i = 0; i < 3; i++) {
		/* a crack signature on lines of its own, far away */
		b->n = 1;
		snprintf(b->line[0].key, GW_SIG_KEY_MAX, "sun.m3k+1j+0");
		b->line[0].order = 190.0625;
		b->line[0].pow = pow(10, MODEL_HEALTHY_DB / 10) + 0.1 * sev[i] * sev[i];
		assert_int_equal(gw_sig_add_run(sig, GW_SIG_CRACK, 0, sev[i], 890, 600, b, 1), 0);
	}
	b->n = 1;
	b->line[0].pow = pow(10, MODEL_HEALTHY_DB / 10);
	assert_int_equal(gw_sig_add_run(sig, GW_SIG_HEALTHY, 0, 0, 890, 600, b, 1), 0);
	assert_int_equal(gw_sig_finish(sig), 0);

	for (int res = 0; res < 2; res++) {
		const double bpo = res ? 8 : 48;
		struct gw_diag *d = NULL;
		char err[GW_ERR_MAX];
		struct gw_dvec *v = &f->v;
		const double fl = pow(10, FLOOR_DB / 10), e = 0.1 * 0.5 * 0.5;
		/* what the block reads at the sun line: at 8 bins an order the planet line is 1/6
		 * bin away: sinc(1/6)^2 / (1 - 1/36)^2 of it */
		const double x = 1.0 / 6, w = sin(M_PI * x) / (M_PI * x) / (1 - x * x);
		const double leak = res ? e * w * w : 0;

		assert_int_equal(gw_diag_new(&f->cfg.diagnosis, INFINITY, NULL, sig, &d, err), 0);
		memset(v, 0, sizeof *v);
		v->rpm_mean = v->rpm_min = v->rpm_max = 890;
		v->t_end_s = 16;
		v->n_sensors = 1;
		v->bins_per_order = bpo;
		snprintf(v->sensor[0].name, sizeof v->sensor[0].name, "s0");
		v->sensor[0].std_g = 5;
		v->sensor[0].peak_v = 1;
		v->sensor[0].has_tsa = true;
		for (int i = 0; i < N_PER_GROUP; i++) {
			add_feat(v, 0, GW_DGROUP_PLANET, i, 10 * log10(fl + e));
			v->f[v->n - 1].order = po + 10 * i;
			snprintf(v->f[v->n - 1].name, sizeof v->f[v->n - 1].name,
				 "s0.planet.m1k%+dj+0", i + 1);
			add_feat(v, 0, GW_DGROUP_SUN, i, 10 * log10(fl + leak));
			v->f[v->n - 1].order = so + 10 * i;
			snprintf(v->f[v->n - 1].name, sizeof v->f[v->n - 1].name,
				 "s0.sun.m1k%+dj+0", i + 1);
			v->f[v->n - 1].on_bin = !res;
			v->f[v->n - 2].on_bin = !res;
		}
		/* a floor: lines at the floor (the model reference takes the block's median) */
		for (int i = 0; i < 3 * N_PER_GROUP; i++) {
			add_feat(v, 0, GW_DGROUP_RING, i, FLOOR_DB);
			v->f[v->n - 1].on_bin = !res;
		}
		gw_diag_block(d, v, &f->r);
		assert_int_equal(f->r.status, GW_DIAG_DIAGNOSED);
		assert_non_null(find(&f->r, GW_DGROUP_PLANET));
		assert_null(find(&f->r, GW_DGROUP_SUN));
		assert_true(f->r.z[GW_DGROUP_SUN] < 1);
		assert_true(find(&f->r, GW_DGROUP_PLANET)->severity > 0.5 / 1.2 &&
			    find(&f->r, GW_DGROUP_PLANET)->severity < 0.5 * 1.2);
		gw_diag_free(d);
	}
	gw_sig_free(sig);
	free(b);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_baseline_is_ok, setup, teardown),
		cmocka_unit_test_setup_teardown(test_spall, setup, teardown),
		cmocka_unit_test_setup_teardown(test_crack, setup, teardown),
		cmocka_unit_test_setup_teardown(test_both, setup, teardown),
		cmocka_unit_test_setup_teardown(test_ring, setup, teardown),
		cmocka_unit_test_setup_teardown(test_gating, setup, teardown),
		cmocka_unit_test_setup_teardown(test_flat_sensor, setup, teardown),
		cmocka_unit_test_setup_teardown(test_model_reference, setup, teardown),
		cmocka_unit_test_setup_teardown(test_not_learned, setup, teardown),
		cmocka_unit_test_setup_teardown(test_faults_json, setup, teardown),
		cmocka_unit_test(test_dfeat_one_family_only),
		cmocka_unit_test_setup_teardown(test_severity_interval, setup, teardown),
		cmocka_unit_test_setup_teardown(test_unknown_severity, setup, teardown),
		cmocka_unit_test(test_leakage_weights),
		cmocka_unit_test_setup_teardown(test_block_length, setup, teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
