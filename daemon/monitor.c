#include "monitor.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "capture.h"
#include "conf/diagref.h"
#include "control.h"
#include "diag/alarmstate.h"
#include "diag/baseline.h"
#include "diag/dfeat.h"
#include "diag/diagnosis.h"
#include "diag/signature.h"
#include "log.h"

#define LEARNED_FILE "baseline-learned.json"
/* diagnosed blocks at ok after which an acknowledge restored from the event log lapses */
#define RESTORE_LAPSE_BLOCKS 3
#define MAX_BIN_INFO 256   /* bins listed in status (of 100 rpm and one block length each) */

struct gw_monitor {
	const struct gw_config *cfg;   /* borrowed: the pipeline's, which outlives the monitor */
	struct gw_rig rig;             /* a view of it */
	double rate_hz, full_scale_v;
	struct gw_baseline *base;
	struct gw_signatures *sig;
	struct gw_diag *diag;
	char off_reason[GW_ERR_MAX];
	struct gw_alarmstate *as;
	struct gw_dvec *v;
	struct gw_diag_result res;
	bool have_res;
	enum gw_level state, prev;
	struct gw_capture *cap;
	char capture_path[4400], capture_err[GW_ERR_MAX];
	struct gw_control *ctl;
	struct gw_baseline_learner *learner;
	double learn_start_s, learn_until_s;
	char learned_path[4400];
	double stream_s, last_block_s;
	double tacho_ok_s;             /* stream time the tacho was last ok (dsp/analysis.h) */
	bool no_tacho, pending;
	enum gw_tacho_state tacho;
	size_t sensor_faults;
	unsigned long long diagnosed, gated, sensor_blocks, not_learned;
	gw_monitor_record_fn record;
	void *record_user;
	enum gw_level restored_ack;   /* acknowledged before the restart (event log) */
	int ok_since_restore;          /* diagnosed blocks at ok while restored_ack holds */
	unsigned capture_errors;
};

static json_t *control_cb(enum gw_ctl_cmd cmd, const char *arg, void *user)
{
	return gw_monitor_command(user, cmd, arg);
}

static int rebuild_diag(struct gw_monitor *d, char err[GW_ERR_MAX])
{
	gw_diag_free(d->diag);
	d->diag = NULL;
	if (!d->base && !d->sig)
		return 0;
	return gw_diag_new(&d->cfg->diagnosis, d->full_scale_v, d->base, d->sig, &d->diag, err);
}

int gw_monitor_new(const struct gw_config *eff, double rate_hz, int channels,
		   double full_scale_v, bool with_control, struct gw_monitor **out,
		   char err[GW_ERR_MAX])
{
	struct gw_monitor *d = calloc(1, sizeof *d);
	struct gw_alarmstate_opts ao;
	struct gw_diagref ref;
	int r = -ENOMEM;

	if (!d) {
		snprintf(err, GW_ERR_MAX, "out of memory");
		return -ENOMEM;
	}
	gw_diagnosis_alarm_opts(&eff->diagnosis, &ao);
	d->cfg = eff;
	d->rig = gw_config_rig(eff);
	d->rate_hz = rate_hz;
	d->full_scale_v = full_scale_v;
	d->v = malloc(sizeof *d->v);
	if (!d->v || gw_alarmstate_new(&ao, &d->as) < 0) {
		snprintf(err, GW_ERR_MAX, "out of memory");
		goto fail;
	}
	/* the same references as `gearwatch diagnose` finds (conf/diagref.h) */
	r = gw_diagref_load(eff, NULL, NULL, &ref, err);
	if (r < 0)
		goto fail;
	if (ref.note[0])
		gw_log(LOG_NOTICE, "%s", ref.note);
	d->base = ref.base;
	d->sig = ref.sig;
	if (d->base) {
		char learned[256];

		gw_baseline_learned_text(d->base, learned, sizeof learned);
		gw_log(strcmp(learned, "no speed") ? LOG_NOTICE : LOG_WARNING,
		       "%s: baseline of %zu blocks, learned at %s (bins of %g rpm; a block at "
		       "another speed is not learned, never diagnosed)", ref.baseline_path,
		       gw_baseline_blocks(d->base), learned, gw_baseline_bin_rpm(d->base));
	}
	r = rebuild_diag(d, err);
	if (r < 0)
		goto fail;
	if (!d->diag)
		snprintf(d->off_reason, sizeof d->off_reason, "diagnosis off: no learned baseline "
			 "([baseline] path) and no signatures ([signatures] path)");
	if (eff->capture.enabled) {
		r = gw_capture_new(eff, rate_hz, channels, &d->cap, err);
		if (r < 0)
			goto fail;
	}
	if (with_control) {
		r = gw_control_new(eff->state_directory, control_cb, d, &d->ctl, err);
		if (r < 0)
			goto fail;
	}
	*out = d;
	return 0;
fail:
	gw_monitor_free(d);
	return r < 0 ? r : -ENOMEM;
}

enum gw_level gw_monitor_state(const struct gw_monitor *d)
{
	return d ? d->state : GW_LEVEL_OK;
}

void gw_monitor_free(struct gw_monitor *d)
{
	if (!d)
		return;
	gw_control_free(d->ctl);
	gw_capture_free(d->cap);
	gw_baseline_learner_free(d->learner);
	gw_diag_free(d->diag);
	gw_sig_free(d->sig);
	gw_baseline_free(d->base);
	gw_alarmstate_free(d->as);
	free(d->v);
	free(d);
}

void gw_monitor_inherit(struct gw_monitor *d, struct gw_monitor *old)
{
	if (!old)
		return;
	/* the statistics carry over as they are: the new thresholds decide at the next block */
	gw_alarmstate_inherit(d->as, old->as);
	d->state = d->prev = gw_alarmstate_state(d->as);
	d->res = old->res;
	d->have_res = old->have_res;
	if (old->learner && !d->learner) {
		d->learner = old->learner;
		old->learner = NULL;
		d->learn_start_s = old->learn_start_s;
		d->learn_until_s = old->learn_until_s;
	}
	if (old->ctl && !d->ctl) {
		d->ctl = old->ctl;
		old->ctl = NULL;
		gw_control_set_user(d->ctl, d);
	}
	d->restored_ack = old->restored_ack;
	d->ok_since_restore = old->ok_since_restore;
	d->stream_s = old->stream_s;
	d->last_block_s = old->last_block_s;
	d->tacho_ok_s = old->tacho_ok_s;
	d->tacho = old->tacho;
	d->no_tacho = old->no_tacho;
}

/* The bins of the learner (or, with none, of the baseline in use) as JSON. */
static json_t *bins_json(const struct gw_monitor *d)
{
	struct gw_baseline_bin_info bins[MAX_BIN_INFO];
	const size_t n = d->learner ? gw_baseline_learner_bins(d->learner, bins, MAX_BIN_INFO)
				    : gw_baseline_bins(d->base, bins, MAX_BIN_INFO);

	return gw_baseline_bins_json(bins, n < MAX_BIN_INFO ? n : MAX_BIN_INFO);
}

static void finish_learning(struct gw_monitor *d)
{
	struct gw_baseline_bin_info bins[MAX_BIN_INFO];
	char text[2048];
	struct gw_baseline *h = NULL;
	char err[GW_ERR_MAX];
	int r = gw_baseline_learner_finish(d->learner, &h);
	const size_t skipped = gw_baseline_learner_skipped(d->learner);

	gw_baseline_learner_free(d->learner);
	d->learner = NULL;
	if (r < 0) {
		gw_log(LOG_WARNING, "baseline learning ended without an analysis block to learn "
		       "(%zu skipped: speed range wider than bin_rpm %g)", skipped,
		       d->cfg->diagnosis.bin_rpm);
		return;
	}
	snprintf(d->learned_path, sizeof d->learned_path, "%s/" LEARNED_FILE,
		 d->cfg->state_directory);
	if (gw_baseline_save(h, d->learned_path, err) < 0) {
		gw_log(LOG_ERR, "%s", err);
		gw_baseline_free(h);
		return;
	}
	gw_baseline_free(d->base);
	d->base = h;
	if (rebuild_diag(d, err) < 0)
		gw_log(LOG_ERR, "diagnosis with the learned baseline: %s", err);
	const size_t n = gw_baseline_bins(h, bins, MAX_BIN_INFO);

	gw_baseline_bins_text(bins, n < MAX_BIN_INFO ? n : MAX_BIN_INFO, text, sizeof text);
	gw_log(LOG_NOTICE, "baseline learned from %zu blocks (%zu skipped: speed range wider "
	       "than a bin), written to %s and in use (set [baseline] path to keep it over a "
	       "restart); bins: %s", gw_baseline_blocks(h), gw_baseline_skipped(h),
	       d->learned_path, text);
	gw_baseline_learned_text(h, text, sizeof text);
	if (strcmp(text, "no speed") == 0)
		gw_log(LOG_WARNING, "the learned baseline has no bin of %d blocks: every block is "
		       "not learned at its speed until a longer learn-baseline", GW_BASELINE_MIN_BLOCKS);
}

static void on_raise(struct gw_monitor *d)
{
	char err[GW_ERR_MAX] = "";
	int r;

	if (!d->cap)
		return;
	r = gw_capture_trigger(d->cap, d->capture_path, sizeof d->capture_path, err);
	d->capture_err[0] = 0;
	d->capture_errors = gw_capture_errors(d->cap);
	if (r < 0 && r != -EBUSY) {
		snprintf(d->capture_err, sizeof d->capture_err, "%s", err);
		d->capture_path[0] = 0;
		gw_log(LOG_WARNING, "event capture: %s", err);
	}
}

bool gw_monitor_block(struct gw_monitor *d, const struct gw_analysis_result *r)
{
	const size_t faults_before = d->sensor_faults;
	const bool was_acked = gw_alarmstate_acked(d->as);
	bool lapsed = false;

	d->last_block_s = r->t_end_s;
	gw_dvec_from_result(r, &d->rig, d->v);
	if (d->learner) {
		/* a skipped block (speed range wider than a bin) is counted by the learner */
		if (gw_baseline_learner_add(d->learner, d->v, r->features, r->n_features) < 0)
			gw_log(LOG_ERR, "baseline learning: out of memory");
		if (r->t_end_s >= d->learn_until_s)
			finish_learning(d);
	}
	if (!d->diag)
		return false;
	const bool was_not_learned = d->have_res && d->res.status == GW_DIAG_NOT_LEARNED;

	gw_diag_block(d->diag, d->v, &d->res);
	d->have_res = true;
	/* a block on the vibration's speed is diagnosed, but the dead tacho stays a fault */
	if (d->no_tacho && d->res.n_sensor_faults < GW_MAX_SENSORS + 1) {
		struct gw_diag_sensor_fault *f = &d->res.sensor_fault[d->res.n_sensor_faults++];

		snprintf(f->sensor, sizeof f->sensor, "tacho");
		f->kind = "no_tacho";
	}
	/* once per stay at unlearned speeds, not every block */
	if (d->res.status == GW_DIAG_NOT_LEARNED && !was_not_learned)
		gw_log(LOG_NOTICE, "diagnosis paused: %s", d->res.reason);
	d->sensor_faults = d->res.n_sensor_faults;
	switch (d->res.status) {
	case GW_DIAG_DIAGNOSED: d->diagnosed++; break;
	case GW_DIAG_GATED: d->gated++; break;
	case GW_DIAG_SENSOR_FAULT: d->sensor_blocks++; break;
	case GW_DIAG_NOT_LEARNED: d->not_learned++; break;
	}
	gw_alarmstate_update(d->as, &(struct gw_alarmstate_block){ .t_start_s = r->t_start_s,
		.t_end_s = r->t_end_s, .z = d->res.z, .severe = d->res.severe });
	d->prev = d->state;
	d->state = gw_alarmstate_state(d->as);
	if (d->state > d->prev)
		on_raise(d);
	if (d->restored_ack && d->res.status == GW_DIAG_DIAGNOSED && d->state == GW_LEVEL_OK &&
	    gw_alarmstate_quiet(d->as))
		d->ok_since_restore++;
	/* the statistics start from 0 after a restart, and a fault still there keeps some of
	 * them above 0 until it raises the state again; RESTORE_LAPSE_BLOCKS diagnosed blocks at
	 * ok with every alert statistic at 0 say it is gone (repaired while stopped), and a new
	 * one must not come up already acknowledged. The lapse is an alarm record of its own, so that the next restart does
	 * not restore the ack either. */
	if (d->restored_ack && d->ok_since_restore >= RESTORE_LAPSE_BLOCKS) {
		gw_log(LOG_NOTICE, "the %s acknowledged before the restart lapses: %d diagnosed "
		       "blocks at ok", gw_level_name(d->restored_ack), d->ok_since_restore);
		d->restored_ack = GW_LEVEL_OK;
		lapsed = true;
	} else if (d->restored_ack && (d->state > d->restored_ack ||
				       (d->state == GW_LEVEL_OK && d->prev > GW_LEVEL_OK))) {
		d->restored_ack = GW_LEVEL_OK;
	} else if (d->restored_ack && d->state > d->prev && !gw_alarmstate_acked(d->as) &&
		   gw_alarmstate_ack(d->as) == 0) {
		gw_log(LOG_NOTICE, "alarm %s: acknowledged before the restart (event log), still "
		       "acknowledged", gw_level_name(d->state));
	}
	return d->state != d->prev || was_acked != gw_alarmstate_acked(d->as) ||
	       faults_before != d->sensor_faults || lapsed;
}

bool gw_monitor_frames(struct gw_monitor *d, const struct gw_block *b,
			const struct gw_analysis_speed *sp)
{
	if (d->cap && b->n_frames) {
		gw_capture_frames(d->cap, b->data, b->n_frames);
		if (gw_capture_errors(d->cap) != d->capture_errors) {
			d->capture_errors = gw_capture_errors(d->cap);
			snprintf(d->capture_err, sizeof d->capture_err, "%s",
				 gw_capture_last_error(d->cap));
			d->capture_path[0] = 0;
			gw_log(LOG_WARNING, "event capture: %s", d->capture_err);
		}
	}
	d->stream_s = (double)(b->first_frame + b->n_frames) / d->rate_hz;
	if (!sp || !d->cfg->has_tacho)
		return false;
	/* the analysis' view of the tacho: flat, or chattering, while the machine runs (a
	 * stopped machine's flat tacho is no fault); counted from when it was last ok, or from
	 * the start when it never was */
	const double since = isfinite(sp->tacho_ok_s) ? sp->tacho_ok_s : 0;
	const bool dead = sp->tacho != GW_TACHO_OK && !sp->stopped;

	d->tacho = sp->tacho;
	d->tacho_ok_s = sp->tacho_ok_s;
	if (!d->no_tacho && d->diag && dead && d->stream_s - since > d->cfg->diagnosis.no_tacho_s) {
		d->no_tacho = true;
		gw_diag_no_tacho(d->stream_s - since, &d->res);
		snprintf(d->res.reason, sizeof d->res.reason, "tacho: %s for %.1f s (%s); speed from "
			 "%s", sp->tacho == GW_TACHO_FLAT ? "no pulse" : "pulses that do not track "
			 "(noise, chatter)", d->stream_s - since, gw_tacho_state_name(sp->tacho),
			 sp->source == GW_SPEED_VIBRATION ? "the vibration" : "nowhere: no analysis");
		d->have_res = true;
		d->sensor_faults = 1;
		d->prev = d->state;
		gw_log(LOG_WARNING, "%s", d->res.reason);
		return true;
	}
	if (d->no_tacho && !dead) {
		d->no_tacho = false;
		gw_log(LOG_NOTICE, "tacho: %s again", sp->tacho == GW_TACHO_OK ? "tracking" :
		       "quiet with the machine (stopped)");
		if (d->have_res && d->res.status == GW_DIAG_SENSOR_FAULT &&
		    d->res.n_sensor_faults == 1 && strcmp(d->res.sensor_fault[0].sensor, "tacho") == 0) {
			/* the fault alone was the result: nothing diagnosed since */
			d->res.n_sensor_faults = 0;
			d->res.status = GW_DIAG_GATED;
			snprintf(d->res.reason, sizeof d->res.reason, "tacho back: waiting for a block");
		} else if (d->have_res && d->res.n_sensor_faults &&
			   strcmp(d->res.sensor_fault[d->res.n_sensor_faults - 1].sensor, "tacho") == 0) {
			d->res.n_sensor_faults--;
		}
		d->sensor_faults = d->res.n_sensor_faults;
		return true;
	}
	return false;
}

bool gw_monitor_take_pending(struct gw_monitor *d)
{
	const bool p = d->pending;

	d->pending = false;
	return p;
}

/* The level member key of m names; ok when it names none (an older log's record). */
static enum gw_level level_in(const json_t *m, const char *key)
{
	enum gw_level l = GW_LEVEL_OK;

	gw_level_parse(json_string_value(json_object_get(m, key)), &l);
	return l;
}

static json_t *diag_json(const struct gw_monitor *d)
{
	json_t *o;

	if (!d->diag)
		return json_pack("{s:s, s:s}", "status", "off", "reason", d->off_reason);
	if (!d->have_res)
		return json_pack("{s:s, s:s}", "status", "waiting", "reference",
				 gw_diag_reference(d->diag));
	o = gw_diag_status_json(&d->res);
	if (o && !d->base)
		json_object_set_new(o, "note", json_string("no learned baseline: compared with the "
							   "model's healthy signature only"));
	return o;
}

/* The alarm state's statistics per component: the evidence growing towards its threshold. */
static json_t *evidence_json(const struct gw_monitor *d)
{
	const char *names[GW_DGROUP_COUNT];

	for (int g = 0; g < GW_DGROUP_COUNT; g++)
		names[g] = gw_dgroup_name((enum gw_dgroup)g);
	return gw_alarmstate_json(d->as, names);
}

/* What became of the blocks so far, the same keys in the status message and in ctl status:
 * a replay's last status says how much of it the diagnosis could judge. */
static void add_block_counts(const struct gw_monitor *d, json_t *o)
{
	json_object_set_new(o, "blocks_diagnosed", json_integer((json_int_t)d->diagnosed));
	json_object_set_new(o, "blocks_gated", json_integer((json_int_t)d->gated));
	json_object_set_new(o, "blocks_sensor_fault", json_integer((json_int_t)d->sensor_blocks));
	json_object_set_new(o, "blocks_not_learned", json_integer((json_int_t)d->not_learned));
}

json_t *gw_monitor_status_json(const struct gw_monitor *d)
{
	json_t *o;

	if (!d || !d->diag)
		return json_pack("{s:s, s:s}", "state", "off", "reason", d ? d->off_reason : "");
	o = json_pack("{s:s, s:b, s:o}", "state", gw_level_name(d->state), "acknowledged",
		      gw_alarmstate_acked(d->as), "evidence", evidence_json(d));
	/* the design rate at the top too, where a reader of the status looks for it */
	json_object_set_new(o, "false_alarms_per_h", json_real(d->cfg->diagnosis.false_alarms_per_h));
	add_block_counts(d, o);
	return o;
}

json_t *gw_monitor_block_json(const struct gw_monitor *d)
{
	if (!d || !d->diag)
		return json_pack("{s:s, s:s}", "status", "off", "reason", d ? d->off_reason : "");
	if (!d->have_res)
		return json_pack("{s:s, s:s}", "status", "waiting", "reason", "");
	return json_pack("{s:s, s:s}", "status", gw_diag_status_name(d->res.status), "reason",
			 d->res.reason);
}

void gw_monitor_annotate(struct gw_monitor *d, json_t *m, enum gw_level rules,
			 enum gw_level rules_prev)
{
	const bool faults = d->have_res && d->res.status == GW_DIAG_DIAGNOSED;

	json_object_set_new(m, "rules_state", json_string(gw_level_name(rules)));
	json_object_set_new(m, "state", json_string(gw_level_name(rules > d->state ? rules : d->state)));
	json_object_set_new(m, "previous", json_string(gw_level_name(rules_prev > d->prev ? rules_prev
											   : d->prev)));
	json_object_set_new(m, "diagnosis_state", json_string(gw_level_name(d->state)));
	json_object_set_new(m, "acknowledged", json_boolean(gw_alarmstate_acked(d->as)));
	json_object_set_new(m, "faults", faults ? gw_diag_faults_json(&d->res) : json_array());
	json_object_set_new(m, "rpm", d->have_res ? json_real(d->res.rpm) : json_null());
	json_object_set_new(m, "diagnosis", diag_json(d));
	if (d->diag)
		json_object_set_new(m, "evidence", evidence_json(d));
	json_object_set_new(m, "capture", d->capture_path[0] && d->state > GW_LEVEL_OK ?
			    json_string(d->capture_path) : json_null());
	if (d->capture_err[0])
		json_object_set_new(m, "capture_error", json_string(d->capture_err));
	/* in the event log, it carries the restored acknowledge on to the next restart */
	if (d->restored_ack)
		json_object_set_new(m, "ack_restored", json_string(gw_level_name(d->restored_ack)));
}

int gw_monitor_control_fd(const struct gw_monitor *d)
{
	return d->ctl ? gw_control_fd(d->ctl) : -1;
}

void gw_monitor_control_readable(struct gw_monitor *d)
{
	if (d->ctl)
		gw_control_on_readable(d->ctl);
}

void gw_monitor_control_tick(struct gw_monitor *d, uint64_t now_ns)
{
	if (d->ctl)
		gw_control_tick(d->ctl, now_ns);
}

json_t *gw_monitor_control_json(const struct gw_monitor *d)
{
	struct gw_control_stats s;

	if (!d->ctl)
		return NULL;
	gw_control_stats(d->ctl, &s);
	return json_pack("{s:I,s:I,s:I,s:I,s:I,s:I}", "served", (json_int_t)s.served,
			 "malformed", (json_int_t)s.malformed, "oversize", (json_int_t)s.oversize,
			 "timed_out", (json_int_t)s.timed_out, "refused_busy",
			 (json_int_t)s.refused_busy, "refused_permission",
			 (json_int_t)s.refused_permission);
}

json_t *gw_monitor_command(struct gw_monitor *d, enum gw_ctl_cmd cmd, const char *arg)
{
	switch (cmd) {
	case GW_CTL_ACK: {
		const enum gw_level s = gw_alarmstate_state(d->as);

		char err[GW_ERR_MAX] = "";
		int r = 0;

		if (gw_alarmstate_ack(d->as) < 0)
			return json_pack("{s:b, s:s}", "ok", 0, "error", "nothing to acknowledge: the "
					 "diagnosis state is ok");
		gw_log(LOG_NOTICE, "alarm %s acknowledged", gw_level_name(s));
		if (!d->record) {
			d->pending = true;
			return json_pack("{s:s, s:b}", "state", gw_level_name(s), "acknowledged", 1);
		}
		r = d->record(d->record_user, err);
		if (r < 0)
			return json_pack("{s:s, s:b, s:b, s:s}", "state", gw_level_name(s),
					 "acknowledged", 1, "logged", 0, "log_error", err);
		return json_pack("{s:s, s:b, s:b}", "state", gw_level_name(s), "acknowledged", 1,
				 "logged", 1);
	}
	case GW_CTL_STATUS: {
		json_t *o = json_pack("{s:s, s:b, s:o, s:s, s:o, s:f}", "state",
			gw_level_name(d->state), "acknowledged", gw_alarmstate_acked(d->as),
			"diagnosis", diag_json(d), "baseline", d->base ? "learned" : "none (model only)",
			"faults", d->have_res && d->res.status == GW_DIAG_DIAGNOSED ?
				  gw_diag_faults_json(&d->res) : json_array(),
			"stream_time_s", d->stream_s);

		if (o && d->diag)
			json_object_set_new(o, "evidence", evidence_json(d));
		if (o)
			add_block_counts(d, o);
		if (o && d->base && !d->learner)
			json_object_set_new(o, "baseline_bins", bins_json(d));
		if (o && d->learner)
			json_object_set_new(o, "learning", json_pack("{s:f, s:f, s:I, s:I, s:o}",
				"since_s", d->learn_start_s, "until_s", d->learn_until_s, "blocks",
				(json_int_t)gw_baseline_learner_blocks(d->learner), "skipped_blocks",
				(json_int_t)gw_baseline_learner_skipped(d->learner), "bins",
				bins_json(d)));
		if (o && d->learned_path[0])
			json_object_set_new(o, "learned_baseline", json_string(d->learned_path));
		if (o && d->cap)
			json_object_set_new(o, "captures", json_pack("{s:I, s:f, s:f, s:I, s:s}",
				"written", (json_int_t)gw_capture_count(d->cap), "bytes",
				gw_capture_dir_bytes(d->cap), "quota_bytes",
				d->cfg->capture.quota_mb * 1e6, "errors",
				(json_int_t)gw_capture_errors(d->cap), "last_error",
				gw_capture_last_error(d->cap)));
		if (o && d->restored_ack)
			json_object_set_new(o, "ack_restored", json_string(gw_level_name(d->restored_ack)));
		return o;
	}
	case GW_CTL_LEARN_BASELINE: {
		double s = d->cfg->diagnosis.learn_s;
		char *end = NULL;

		if (arg) {
			s = strtod(arg, &end);
			if (end == arg || *end || !(s >= 1) || !isfinite(s))
				return json_pack("{s:b, s:s}", "ok", 0, "error", "learn-baseline: expected "
						 "seconds >= 1");
		}
		if (d->learner)
			return json_pack("{s:b, s:s}", "ok", 0, "error", "a baseline is being learned "
					 "already (see status)");
		if (gw_baseline_learner_new(&d->cfg->gearbox, d->cfg->diagnosis.bin_rpm, &d->learner) < 0)
			return json_pack("{s:b, s:s}", "ok", 0, "error", "out of memory");
		d->learn_start_s = d->stream_s;
		d->learn_until_s = d->stream_s + s;
		gw_log(LOG_NOTICE, "learning a healthy baseline for %g s of stream", s);
		return json_pack("{s:f, s:f, s:s, s:f, s:i}", "learning_s", s,
				 "until_stream_time_s", d->learn_until_s, "writes", LEARNED_FILE
				 " in the state directory", "bin_rpm", d->cfg->diagnosis.bin_rpm,
				 "min_blocks", GW_BASELINE_MIN_BLOCKS);
	}
	case GW_CTL_COUNT:
		break;
	}
	return json_pack("{s:b, s:s}", "ok", 0, "error", "unknown command");
}

void gw_monitor_set_recorder(struct gw_monitor *d, gw_monitor_record_fn fn, void *user)
{
	d->record = fn;
	d->record_user = user;
}

enum gw_level gw_monitor_restore_ack(struct gw_monitor *d, const json_t *last_alarm)
{
	const enum gw_level s = level_in(last_alarm, "diagnosis_state");
	const enum gw_level carried = level_in(last_alarm, "ack_restored");

	if (json_is_true(json_object_get(last_alarm, "acknowledged")) && s > GW_LEVEL_OK)
		d->restored_ack = s;
	else if (carried > GW_LEVEL_OK)
		d->restored_ack = carried; /* that run had not come back to the alarm yet */
	return d->restored_ack;
}
