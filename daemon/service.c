#include "service.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>
#include <zmq.h>

#include "dsp/fftwisdom.h"

#include "acquire.h"
#include "alarm.h"
#include "eventlog.h"
#include "featref.h"
#include "history.h"
#include "log.h"
#include "monitor.h"
#include "privdrop.h"
#include "process.h"
#include "publish.h"
#include "ring.h"
#include "source.h"
#include "zap.h"

#define TICK_NS 100000000ull       /* timerfd period */
#define MAX_BLOCKS_PER_TURN 16     /* then back to poll, so that signals and timers run */
#define LINGER_MS 5000             /* queued messages may leave for this long at exit */

/* Everything a reload may replace; built completely before it replaces the running one. */
struct pipeline {
	/* The effective configuration: as loaded, with the channel map of the replayed
	 * recording's sidecar when it had one. The pipeline owns it; its parts (and the loop)
	 * borrow it, and go with it: a reload builds a new pipeline around a new configuration
	 * and frees the old one whole. */
	struct gw_config *cfg;
	struct gw_source *src;         /* works from its own copies of [source] and [can] */
	struct gw_ring *ring;
	struct gw_process *proc;
	struct gw_featref *baseline;
	struct gw_alarms *alarms;
	struct gw_monitor *diag;      /* diagnosis, alarm state, capture, control socket */
	struct gw_pub *pub;
	struct gw_eventlog *log;
	struct gw_dhistory *hist;      /* NULL: no history */
	struct gw_zap_cfg curve;       /* [publish] curve_*: the key pair, the allowed list */
	bool sidecar;                  /* channel map taken from the recording */
	double full_scale_v;           /* where the samples clip (gw_config_full_scale_v) */
};

struct svc {
	struct pipeline p;
	struct gw_acquire *acq;
	void *zctx;
	struct gw_zap *zap;            /* started with the first CURVE configuration */
	int sfd, tfd;
	uint64_t start_ns;
	uint64_t watchdog_ns, last_watchdog_ns, blocks_at_watchdog;
	uint64_t last_status_ns, last_alarm_ns;
	uint64_t last_log_retry_ns;    /* a failing event log is retried on the tick */
	double stream_time_s;
	/* the wall clock of stream time 0, in ms: a replay's start (sidecar, file, [source]
	 * start_time), a live source's first block less its stream time */
	bool have_epoch;
	int64_t epoch_ms;
	json_t *feature_units;         /* name -> unit of the features, for the history */
	json_t *level_units;           /* and of the levels */
	uint64_t stall_after;          /* test hook: stop consuming after this many blocks */
	bool stalled;
	uint64_t consumed;             /* blocks taken from the ring, all pipelines */
	uint64_t dropped_at_stop, dropped_at_reload;
	uint64_t reloads, reloads_refused;
	uint64_t analysis_dropped, analysis_gaps;
	double latency_last_s, latency_max_s, latency_sum_s;
	uint64_t latency_n;
	bool ended;
	/* the loop has started the acquisition: a reload restarts what it stopped (one during the
	 * wait for a subscriber leaves the start to the loop, or two threads would fill the ring) */
	bool acquiring;
	int exit_status;
	struct gw_fftwisdom *wisdom;   /* the FFT plans kept in the state directory */
};

/* --- building ---------------------------------------------------------------------------- */

/* FFTW's wisdom from the state directory, before the first pipeline makes its plans: a daemon
 * that has run before rebuilds them from it instead of planning (all plans are FFTW_ESTIMATE,
 * the same with or without it). Planning and wisdom stay in this, the main, thread: FFTW's
 * planner is not thread-safe. A file that cannot be used is only a warning. */
static void wisdom_load(struct svc *v, const char *dir)
{
	char msg[GW_ERR_MAX];
	int n[GW_FFTWISDOM_N];

	if (gw_fftwisdom_new(dir, &v->wisdom) < 0)
		return;
	for (int p = 0; p < GW_FFTWISDOM_N; p++) {
		n[p] = gw_fftwisdom_import(v->wisdom, p, msg);
		if (n[p] < 0)
			gw_log(LOG_WARNING, "%s; the FFTs are planned from scratch and the file "
			       "replaced", msg);
	}
	if (n[GW_FFTWISDOM_DOUBLE] > 0 || n[GW_FFTWISDOM_SINGLE] > 0)
		gw_log(LOG_INFO, "FFT wisdom: %d entries from %s, %d from %s",
		       n[GW_FFTWISDOM_DOUBLE] > 0 ? n[GW_FFTWISDOM_DOUBLE] : 0,
		       gw_fftwisdom_path(v->wisdom, GW_FFTWISDOM_DOUBLE),
		       n[GW_FFTWISDOM_SINGLE] > 0 ? n[GW_FFTWISDOM_SINGLE] : 0,
		       gw_fftwisdom_path(v->wisdom, GW_FFTWISDOM_SINGLE));
}

/* After a pipeline made its plans: what was new goes back to the files. */
static void wisdom_save(struct svc *v)
{
	char msg[GW_ERR_MAX];
	bool wrote = false;

	if (!v->wisdom)
		return;
	if (strcmp(gw_fftwisdom_dir(v->wisdom), v->p.cfg->state_directory) != 0) {
		/* a reload moved the state directory: all the plans go to the new one */
		struct gw_fftwisdom *w;

		if (gw_fftwisdom_new(v->p.cfg->state_directory, &w) < 0)
			return;
		gw_fftwisdom_free(v->wisdom);
		v->wisdom = w;
	}
	for (int p = 0; p < GW_FFTWISDOM_N; p++) {
		const int n = gw_fftwisdom_export(v->wisdom, p, msg);

		if (n < 0)
			gw_log(LOG_WARNING, "%s; the next start plans its FFTs again", msg);
		else if (n > 0)
			gw_log(LOG_INFO, "FFT wisdom: new plans, %d entries written to %s", n,
			       gw_fftwisdom_path(v->wisdom, p));
		wrote |= n != 0;
	}
	if (!wrote)
		gw_log(LOG_INFO, "FFT wisdom: every plan from %s and %s, nothing new",
		       gw_fftwisdom_path(v->wisdom, GW_FFTWISDOM_DOUBLE),
		       gw_fftwisdom_path(v->wisdom, GW_FFTWISDOM_SINGLE));
}

static void pipeline_free(struct pipeline *p, int linger_ms)
{
	gw_process_free(p->proc);
	gw_alarms_free(p->alarms);
	gw_monitor_free(p->diag);
	gw_featref_free(p->baseline);
	if (p->src) {
		p->src->ops->close(p->src);
		free(p->src);
	}
	gw_ring_free(p->ring);
	gw_pub_free(p->pub, linger_ms);
	gw_eventlog_close(p->log);
	gw_dhistory_stop(p->hist);
	gw_zap_cfg_clear(&p->curve);
	free(p->cfg);
	memset(p, 0, sizeof *p);
}

static void emit(const struct gw_analysis_result *r, double latency_s, void *user);
static void emit_levels(const struct gw_levels_result *r, double latency_s, void *user);
static void emit_map(const struct gw_analysis_map_row *row, void *user);
static int record_alarm(void *user, char err[GW_ERR_MAX]);

/* Open the source described by cfg; strict checks that need no device first. */
static int open_source(const struct gw_config *cfg, struct gw_source **out, char err[GW_ERR_MAX])
{
	struct gw_source *s = malloc(sizeof *s);
	int r;

	if (!s)
		return -ENOMEM;
	gw_source_init(s, cfg);
	r = s->ops->open(s, err);
	if (r < 0) {
		free(s);
		return r;
	}
	*out = s;
	return 0;
}

/* Every channel of cfg's map is one the source gives (channels), and there is an
 * accelerometer and a tacho to analyse. A refusal names the configuration's line and what is
 * read (a sidecar's map always fits its recording: gw_recording_map checks that). */
static int check_channels(const struct gw_config *cfg, const struct gw_source *s, int channels,
			  char err[GW_ERR_MAX])
{
	char input[4200];

	if (cfg->n_sensors == 0 || !cfg->has_tacho) {
		gw_errf(err, "%s: the analysis needs at least one [sensor.NAME] and a [tacho] (or a "
			"recording sidecar that names them)", cfg->path);
		return -EINVAL;
	}
	gw_source_describe(s, input, sizeof input);
	for (size_t i = 0; i < cfg->n_sensors; i++) {
		const struct gw_sensor_cfg *sc = &cfg->sensor[i];

		if (sc->channel >= channels) {
			gw_errf(err, "%s:%d: [sensor.%s] channel %d: %s has only %d channels",
				cfg->path, sc->line, sc->name, sc->channel, input, channels);
			return -EINVAL;
		}
	}
	if (cfg->tacho.channel >= channels) {
		gw_errf(err, "%s: [tacho] channel %d: %s has only %d channels", cfg->path,
			cfg->tacho.channel, input, channels);
		return -EINVAL;
	}
	return 0;
}

/* A tacho threshold no pulse can cross: above the input's full scale. "" when it can. */
static void tacho_warning(const struct gw_config *cfg, double full_scale_v,
			  char out[GW_ERR_MAX])
{
	const double top = cfg->tacho.threshold_v + cfg->tacho.hysteresis_v;

	out[0] = '\0';
	if (cfg->has_tacho && isfinite(full_scale_v) && top >= full_scale_v)
		gw_errf(out, "%s: [tacho] threshold_v %g V + hysteresis_v %g V is not below "
			 "the input's full scale of %g V ([source] full_scale_v): no pulse can cross "
			 "it, and no block will be analysed", cfg->path, cfg->tacho.threshold_v,
			 cfg->tacho.hysteresis_v, full_scale_v);
}

/* Configurations are compared bytewise: gw_config_defaults() zeroes the whole struct before
 * the parser fills it field by field, so padding compares equal, and a difference such as
 * -0.0 against 0.0 only costs a needless reopen. */
static bool same_config(const void *a, const void *b, size_t size)
{
	return memcmp(a, b, size) == 0; /* NOLINT(bugprone-suspicious-memory-comparison) */
}

/* Whether an analysis built from a would be the one built from b (sensor lines aside). */
static bool same_analysis(const struct gw_config *a, const struct gw_config *b)
{
	if (!same_config(&a->gearbox, &b->gearbox, sizeof a->gearbox) ||
	    !same_config(&a->tacho, &b->tacho, sizeof a->tacho) || a->has_tacho != b->has_tacho ||
	    !same_config(&a->analysis, &b->analysis, sizeof a->analysis) ||
	    a->diagnosis.bin_rpm != b->diagnosis.bin_rpm || a->n_sensors != b->n_sensors)
		return false;
	for (size_t i = 0; i < a->n_sensors; i++) {
		const struct gw_sensor_cfg *x = &a->sensor[i], *y = &b->sensor[i];

		if (strcmp(x->name, y->name) != 0 || x->channel != y->channel ||
		    x->sensitivity_mv_per_g != y->sensitivity_mv_per_g ||
		    x->angle_deg != y->angle_deg)
			return false;
	}
	return true;
}

/* Build the parts of a pipeline in p around cfg, which it takes (freed with the pipeline, or
 * here on failure). keep_src / keep_pub / keep_log: reuse the running ones from old (moved,
 * not copied, on success). */
static int pipeline_build(struct svc *v, struct pipeline *p, struct gw_config *cfg,
			  struct pipeline *old, char err[GW_ERR_MAX])
{
	const bool keep_src = old &&
			      same_config(&old->cfg->source, &cfg->source, sizeof cfg->source) &&
			      same_config(&old->cfg->can, &cfg->can, sizeof cfg->can) &&
			      (cfg->source.type == GW_SOURCE_REPLAY ||
			       cfg->source.type == GW_SOURCE_ALSA ||
			       same_config(&old->cfg->tacho, &cfg->tacho, sizeof cfg->tacho));
	/* the same endpoint always keeps its socket: a second one cannot bind the address the
	 * running one holds (a new hwm is set on the kept one) */
	const bool keep_pub = old && strcmp(old->cfg->publish.endpoint, cfg->publish.endpoint) == 0;
	const bool keep_log = old && strcmp(old->cfg->state_directory, cfg->state_directory) == 0;
	char hist_path[sizeof cfg->state_directory + sizeof cfg->history.path];
	char old_hist_path[sizeof hist_path] = "";
	int r;

	gw_config_history_path(cfg, hist_path, sizeof hist_path);
	if (old)
		gw_config_history_path(old->cfg, old_hist_path, sizeof old_hist_path);
	/* the same database keeps its writer (and what it has queued) */
	const bool keep_hist = old && old->hist && strcmp(hist_path, old_hist_path) == 0;

	memset(p, 0, sizeof *p);
	p->cfg = cfg;
	if (!keep_src) {
		r = open_source(cfg, &p->src, err);
		if (r < 0)
			goto fail;
		p->sidecar = p->src->map_from_sidecar;
		if (p->sidecar)
			gw_config_set_map(cfg, &p->src->map);
		p->full_scale_v = gw_config_full_scale_v(cfg, p->src->integer_samples);
	} else {
		/* the running replay keeps the map it took from its recording */
		if (old->sidecar) {
			struct gw_chanmap map;

			gw_config_get_map(old->cfg, &map);
			gw_config_set_map(cfg, &map);
		}
		p->sidecar = old->sidecar;
		p->full_scale_v = old->full_scale_v;
	}
	const struct gw_source *s = keep_src ? old->src : p->src;
	/* a reload that leaves the analysis as it is (alarms, names, publishing) keeps it
	 * running: its partial block, tacho lock and block numbers stay */
	const bool keep_proc = keep_src && same_analysis(old->cfg, cfg);

	r = check_channels(cfg, s, s->channels, err);
	if (r < 0)
		goto fail;
	if (!keep_proc) {
		r = gw_process_new(cfg, s->rate, s->channels, emit, emit_levels, emit_map, v,
				   &p->proc, err);
		if (r < 0)
			goto fail;
	}
	if (cfg->baseline_path[0]) {
		r = gw_featref_load(cfg->baseline_path, &p->baseline, err);
		if (r < 0)
			goto fail;
	}
	r = gw_alarms_new(cfg, p->baseline, &p->alarms, err);
	if (r < 0)
		goto fail;
	r = gw_monitor_new(cfg, s->rate, s->channels, p->full_scale_v, old == NULL, &p->diag,
			   err);
	if (r < 0)
		goto fail;
	r = gw_zap_cfg_load(&cfg->publish, &p->curve, err);
	if (r < 0)
		goto fail;
	if (p->curve.enabled && !v->zap) {
		r = gw_zap_start(v->zctx, &v->zap, err);
		if (r < 0)
			goto fail;
		/* the first list is in place before the publisher binds: an allowed client that
		 * connects at once is not refused (libzmq does not retry a refused handshake) */
		gw_zap_set_list(v->zap, p->curve.allowed);
		p->curve.allowed = NULL;
	}
	const struct gw_zapauth_keys *server = p->curve.enabled ? &p->curve.server : NULL;

	if (keep_pub && !gw_pub_same_security(old->pub, server)) {
		/* a second socket cannot bind the address the running one holds, and rebinding
		 * that one in place races libzmq's asynchronous unbind (EADDRINUSE; for ipc://
		 * the old listener unlinks the new socket file) */
		snprintf(err, GW_ERR_MAX, "[publish]: CURVE %s on the same endpoint needs a "
			 "restart (systemctl restart gearwatchd); the allowed-clients list alone "
			 "reloads", !p->curve.enabled ? "turned off" :
			 old->curve.enabled ? "with a new key pair" : "turned on");
		r = -EBUSY;
		goto fail;
	}
	gw_monitor_set_recorder(p->diag, record_alarm, v);
	if (!keep_pub) {
		r = gw_pub_new(v->zctx, cfg->publish.endpoint, cfg->publish.hwm, cfg->daemon.machine,
			       server, &p->pub, err);
		if (r < 0)
			goto fail;
	}
	if (!keep_log) {
		r = gw_eventlog_open(cfg->state_directory, &p->log, err);
		if (r < 0)
			goto fail;
	}
	if (!keep_hist) {
		r = gw_dhistory_start(hist_path, &cfg->history, &p->hist, err);
		if (r < 0)
			goto fail;
	}
	if (!keep_src) {
		r = gw_ring_new((size_t)cfg->source.ring_blocks, (uint32_t)cfg->source.block_frames,
				(uint32_t)p->src->channels, &p->ring);
		if (r < 0) {
			snprintf(err, GW_ERR_MAX, "cannot allocate the ring: %s", strerror(-r));
			goto fail;
		}
	}
	/* success: take over what is kept */
	if (keep_proc) {
		p->proc = old->proc;
		old->proc = NULL;
	}
	if (keep_src) {
		p->src = old->src;
		p->ring = old->ring;
		old->src = NULL;
		old->ring = NULL;
	}
	if (keep_pub) {
		p->pub = old->pub;
		old->pub = NULL;
		gw_pub_set_machine(p->pub, cfg->daemon.machine);
		if (old->cfg->publish.hwm != cfg->publish.hwm) {
			gw_pub_set_hwm(p->pub, cfg->publish.hwm);
			gw_log(LOG_INFO, "[publish] hwm %d applies to subscribers that connect from "
			       "now on; connected ones keep %d", cfg->publish.hwm,
			       old->cfg->publish.hwm);
		}
	}
	if (keep_log) {
		p->log = old->log;
		old->log = NULL;
	}
	if (keep_hist) {
		p->hist = old->hist;
		old->hist = NULL;
		gw_dhistory_configure(p->hist, &cfg->history);
	}
	if (v->zap) {
		/* a reload's list (the running publisher used the old one until now) */
		if (p->curve.allowed || !p->curve.enabled)
			gw_zap_set_list(v->zap, p->curve.allowed);
		p->curve.allowed = NULL;
		if (p->curve.enabled)
			gw_log(LOG_INFO, "CURVE: %zu allowed client keys from %s",
			       gw_zap_list_size(v->zap), cfg->publish.curve_allowed_clients);
	}
	if (old && !keep_proc && old->proc)
		gw_process_continue(p->proc, old->proc);
	if (old)
		gw_alarms_inherit(p->alarms, old->alarms);
	if (old)
		gw_monitor_inherit(p->diag, old->diag);
	return 0;
fail:
	pipeline_free(p, 0);
	return r;
}

/* --- messages ---------------------------------------------------------------------------- */

static json_t *num(double x)
{
	return isfinite(x) ? json_real(x) : json_null();
}

/* The wall clock of a source that dates its stream (a replay, a candump log): [source]
 * start_time wins over what the source found. false for a live source. */
static bool source_epoch(const struct pipeline *p, int64_t *ms)
{
	if (p->cfg->source.start_time[0]) {
		*ms = p->cfg->source.start_ms;
		return true;
	}
	if (p->src->has_start) {
		*ms = p->src->start_ms;
		return true;
	}
	return false;
}

/* When stream time t_s was measured, in ms since the epoch. A live stream not yet dated is
 * dated now (its first block normally does it in consume). */
static int64_t measured_ms(struct svc *v, double t_s)
{
	if (!isfinite(t_s))
		t_s = v->stream_time_s;
	if (!v->have_epoch) {
		v->epoch_ms = (int64_t)llround((gw_wall_now() - t_s) * 1000);
		v->have_epoch = true;
	}
	return v->epoch_ms + (int64_t)llround(t_s * 1000);
}

/* The history's hook beside gw_pub_send: a copy of the message as published goes to the
 * history thread, dated by its "time_ms" (else its stream time). A new topic is one more
 * call, with the kind of its topic. */
static void history_keep(struct svc *v, const char *kind, const json_t *m, const json_t *units)
{
	const json_t *t = json_object_get(m, "time_ms");
	const int64_t t_ms = json_is_integer(t) ? (int64_t)json_integer_value(t) :
			     measured_ms(v, json_number_value(json_object_get(m, "stream_time_s")));

	gw_dhistory_message(v->p.hist, kind, m, units, t_ms);
}

static double mono_s(const struct svc *v)
{
	return (double)(gw_now_ns() - v->start_ns) * 1e-9;
}

/* Append to the event log; a failure (a full disk) is logged and counted, and processing
 * goes on. The first append that works after failures is preceded by a "log_resumed"
 * record saying how many events were lost. */
static void resume_log(struct svc *v)
{
	struct gw_eventlog *l = v->p.log;
	const uint64_t pending = gw_eventlog_lost_pending(l);
	char wall[32];
	json_t *m;

	v->last_log_retry_ns = gw_now_ns();
	if (!pending)
		return;
	gw_format_wall_time(gw_wall_now(), wall);
	m = json_pack("{s:s,s:i,s:s,s:s,s:o,s:I}", "event", "log_resumed", "schema",
		      GW_SCHEMA_VERSION, "machine", v->p.cfg->daemon.machine, "wall_time", wall,
		      "stream_time_s", num(v->stream_time_s), "lost_events", (json_int_t)pending);
	if (m && gw_eventlog_try_append(l, m) == 0) {
		gw_log(LOG_NOTICE, "%s is writable again: %llu events were lost",
		       gw_eventlog_path(l), (unsigned long long)pending);
		gw_eventlog_clear_pending(l);
	}
	json_decref(m);
}

static int log_event(struct svc *v, json_t *ev)
{
	struct gw_eventlog *l = v->p.log;
	int r;

	resume_log(v);
	r = gw_eventlog_append(l, ev);
	if (r < 0)
		gw_log(LOG_ERR, "cannot append to %s: %s (%llu events lost since start; processing "
		       "goes on)", gw_eventlog_path(l), strerror(-r),
		       (unsigned long long)gw_eventlog_lost(l));
	return r;
}

/* What status, features and the event log report: the higher of the threshold rules' state
 * and the diagnosis' (the alarm message gets the same from gw_monitor_annotate). */
static const char *overall_state(const struct svc *v)
{
	const enum gw_level rules = gw_alarms_state(v->p.alarms);
	const enum gw_level diag = gw_monitor_state(v->p.diag);

	return gw_level_name(diag > rules ? diag : rules);
}

/* A state change goes to the event log before it is published (with the header the
 * publisher gives it: the same seq), so that no subscriber has an alarm the log lacks.
 * Returns the event log's result for a change, else 0. */
static int send_alarm(struct svc *v, bool change, double stream_time_s)
{
	const enum gw_level rules = gw_alarms_state(v->p.alarms);
	const enum gw_level rules_prev = change ? gw_alarms_previous(v->p.alarms) : rules;
	int r = 0;

	json_t *m = json_pack("{s:o,s:I,s:s,s:s,s:b,s:o}", "stream_time_s", num(stream_time_s),
			      "time_ms", (json_int_t)measured_ms(v, stream_time_s),
			      "state", gw_level_name(rules), "previous", gw_level_name(rules_prev),
			      "change", change, "rules", gw_alarms_rules_json(v->p.alarms));

	gw_monitor_annotate(v->p.diag, m, rules, rules_prev);
	gw_pub_stamp(v->p.pub, GW_TOPIC_ALARM, m);
	if (change) {
		json_object_set_new(m, "event", json_string("alarm"));
		r = log_event(v, m);
		json_object_del(m, "event");
		gw_log(LOG_WARNING, "alarm state %s -> %s at stream time %.3f s",
		       json_string_value(json_object_get(m, "previous")),
		       json_string_value(json_object_get(m, "state")), stream_time_s);
	}
	gw_pub_send_stamped(v->p.pub, GW_TOPIC_ALARM, m);
	history_keep(v, "alarm", m, NULL);
	json_decref(m);
	v->last_alarm_ns = gw_now_ns();
	return r;
}

/* The diagnosis' recorder: an ack is published and on disk before ctl hears "ok". */
static int record_alarm(void *user, char err[GW_ERR_MAX])
{
	struct svc *v = user;
	const int r = send_alarm(v, true, v->stream_time_s);

	if (r < 0)
		snprintf(err, GW_ERR_MAX, "%s: %s", gw_eventlog_path(v->p.log), strerror(-r));
	return r;
}

static void emit(const struct gw_analysis_result *r, double latency_s, void *user)
{
	struct svc *v = user;
	json_t *features = json_object();

	v->latency_last_s = latency_s;
	v->latency_sum_s += latency_s;
	v->latency_n++;
	if (latency_s > v->latency_max_s)
		v->latency_max_s = latency_s;
	v->analysis_dropped = r->dropped_blocks;
	v->analysis_gaps = r->gaps;
	gw_alarms_begin(v->p.alarms);
	for (size_t i = 0; i < r->n_features; i++) {
		json_object_set_new(features, r->features[i].name, num(r->features[i].value));
		gw_alarms_feature(v->p.alarms, r->features[i].name, r->features[i].value);
	}
	const bool rules_changed = gw_alarms_end(v->p.alarms);
	const bool changed = gw_monitor_block(v->p.diag, r) || rules_changed;
	json_t *m = json_pack("{s:o,s:{s:I,s:o,s:o,s:s,s:o,s:o},s:{s:o,s:o,s:o},s:o,s:s,s:o}",
			      "stream_time_s", num(r->t_end_s),
			      "block", "index", (json_int_t)r->block, "t_start_s", num(r->t_start_s),
			      "t_end_s", num(r->t_end_s), "ref", gw_shaft_name(r->ref),
			      "ref_revs", num(r->ref_revs), "carrier_revs", num(r->carrier_revs),
			      "rpm", "mean", num(r->rpm_mean), "min", num(r->rpm_min), "max",
			      num(r->rpm_max), "latency_ms", num(latency_s * 1e3), "alarm_state",
			      overall_state(v), "features", features);

	if (r->t_end_s > v->stream_time_s)
		v->stream_time_s = r->t_end_s;
	const int64_t t_ms = measured_ms(v, r->t_end_s);

	json_object_set_new(m, "time_ms", json_integer((json_int_t)t_ms));
	json_object_set_new(m, "speed_source", json_string(gw_speed_source_name(r->speed_source)));
	json_object_set_new(m, "operating_state", json_string(gw_opstate_name(r->state)));
	json_object_set_new(m, "diagnosis", gw_monitor_block_json(v->p.diag));
	if (v->p.hist && json_object_size(v->feature_units) != r->n_features) {
		json_decref(v->feature_units);
		v->feature_units = json_object();
		for (size_t i = 0; i < r->n_features; i++)
			json_object_set_new(v->feature_units, r->features[i].name,
					    json_string(r->features[i].unit ? r->features[i].unit : ""));
	}
	gw_pub_send(v->p.pub, GW_TOPIC_FEATURES, m);
	history_keep(v, "features", m, v->feature_units);
	gw_dhistory_spectra(v->p.hist, v->p.cfg->daemon.machine, r, t_ms);
	json_decref(m);
	if (changed)
		send_alarm(v, true, r->t_end_s);
}

/* Where the speed comes from now (dsp/analysis.h), "none" without a processing. */
static const char *speed_source(const struct svc *v)
{
	struct gw_analysis_speed sp;

	if (!v->p.proc)
		return gw_speed_source_name(GW_SPEED_NONE);
	gw_process_speed(v->p.proc, &sp);
	return gw_speed_source_name(sp.source);
}

/* Every levels interval: the levels message, and the threshold rules on levels.<name>, so
 * that they decide every interval instead of every block. */
static void emit_levels(const struct gw_levels_result *r, double latency_s, void *user)
{
	struct svc *v = user;
	json_t *levels = json_object();
	char name[GW_LEVEL_NAME_MAX + 8];

	gw_alarms_begin(v->p.alarms);
	for (size_t i = 0; i < r->n_values; i++) {
		json_object_set_new(levels, r->values[i].name, num(r->values[i].value));
		snprintf(name, sizeof name, "levels.%s", r->values[i].name);
		gw_alarms_feature(v->p.alarms, name, r->values[i].value);
	}
	const bool changed = gw_alarms_end(v->p.alarms);
	json_t *m = json_pack("{s:o,s:o,s:I,s:o,s:s,s:o,s:s,s:o}", "stream_time_s",
			      num(r->t_end_s), "interval_s", num(r->interval_s), "frames",
			      (json_int_t)r->frames, "rpm", num(r->rpm), "operating_state",
			      gw_opstate_name(r->state), "latency_ms", num(latency_s * 1e3),
			      "alarm_state", overall_state(v), "levels", levels);

	if (r->t_end_s > v->stream_time_s)
		v->stream_time_s = r->t_end_s;
	json_object_set_new(m, "time_ms", json_integer((json_int_t)measured_ms(v, r->t_end_s)));
	json_object_set_new(m, "speed_source", json_string(speed_source(v)));
	if (v->p.hist && json_object_size(v->level_units) != r->n_values) {
		json_decref(v->level_units);
		v->level_units = json_object();
		for (size_t i = 0; i < r->n_values; i++)
			json_object_set_new(v->level_units, r->values[i].name,
					    json_string(r->values[i].unit ? r->values[i].unit : ""));
	}
	gw_pub_send(v->p.pub, GW_TOPIC_LEVELS, m);
	history_keep(v, "levels", m, v->level_units);
	json_decref(m);
	if (changed)
		send_alarm(v, true, r->t_end_s);
}

static void emit_map(const struct gw_analysis_map_row *row, void *user)
{
	struct svc *v = user;

	gw_dhistory_map_row(v->p.hist, v->p.cfg->daemon.machine, row,
			    measured_ms(v, row->t_start_s), measured_ms(v, row->t_end_s));
}

static json_t *status_json(struct svc *v, const char *state, bool final)
{
	const struct gw_source_stats *st = &v->p.src->stats;
	const struct gw_can_counters *c = &st->can;
	struct gw_pub_stats ps;
	json_t *can = NULL;

	gw_pub_stats(v->p.pub, &ps);

	if (v->p.cfg->source.type == GW_SOURCE_CAN || v->p.cfg->source.type == GW_SOURCE_CANDUMP)
		can = json_pack("{s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I}",
				"frames", (json_int_t)gw_source_stat_get(c, frames),
				"accel_frames", (json_int_t)gw_source_stat_get(c, accel_frames),
				"tacho_frames", (json_int_t)gw_source_stat_get(c, tacho_frames),
				"lost_frames", (json_int_t)gw_source_stat_get(c, lost_frames),
				"lost_samples", (json_int_t)gw_source_stat_get(c, lost_samples),
				"lost_tacho", (json_int_t)gw_source_stat_get(c, lost_tacho),
				"unknown_ids", (json_int_t)gw_source_stat_get(c, unknown_ids),
				"remote", (json_int_t)gw_source_stat_get(c, remote),
				"malformed", (json_int_t)gw_source_stat_get(c, malformed),
				"error_frames", (json_int_t)gw_source_stat_get(c, error_frames),
				"bus_off", (json_int_t)gw_source_stat_get(c, bus_off),
				"pulses", (json_int_t)gw_source_stat_get(c, pulses),
				"unmatched_pulses", (json_int_t)gw_source_stat_get(c, unmatched_pulses),
				"bad_mtu", (json_int_t)gw_source_stat_get(st, bad_mtu),
				"time_jumps", (json_int_t)gw_source_stat_get(st, time_jumps));
	json_t *src = json_pack(
		"{s:s,s:f,s:i,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:b}",
		"type", gw_source_type_name(v->p.cfg->source.type), "rate_hz", v->p.src->rate,
		"channels", v->p.src->channels,
		"frames", (json_int_t)gw_source_stat_get(st, frames),
		"blocks", (json_int_t)gw_source_stat_get(st, blocks),
		"gaps", (json_int_t)gw_source_stat_get(st, gaps),
		"lost_frames", (json_int_t)gw_source_stat_get(st, lost_frames),
		"xruns", (json_int_t)gw_source_stat_get(st, xruns),
		"reopens", (json_int_t)gw_source_stat_get(st, reopens),
		"open_failures", (json_int_t)gw_source_stat_get(st, open_failures),
		"bad_samples", (json_int_t)gw_source_stat_get(st, bad_samples),
		"device_lost", v->acq ? gw_acquire_device_lost(v->acq) : false);

	if (can)
		json_object_set_new(src, "can", can);
	const int log_errno = gw_eventlog_last_error(v->p.log);
	json_t *elog = json_pack("{s:s,s:b,s:I,s:I,s:o,s:I}", "path", gw_eventlog_path(v->p.log),
				 "ok", log_errno == 0,
				 "lost_events", (json_int_t)gw_eventlog_lost(v->p.log),
				 "lost_in_outage", (json_int_t)gw_eventlog_lost_pending(v->p.log),
				 "error", log_errno ? json_string(strerror(log_errno)) : json_null(),
				 "repaired_bytes", (json_int_t)gw_eventlog_repaired(v->p.log));
	json_t *st_msg = json_pack(
		"{s:o,s:s,s:b,s:f,s:o,s:s,s:o,s:{s:i,s:I,s:I,s:I,s:I},"
		"s:{s:I,s:I,s:I,s:I,s:I,s:b,s:{s:o,s:o,s:o}},s:{s:I,s:I,s:I,s:I,s:i},s:{s:I,s:I}}",
		"stream_time_s", num(v->stream_time_s), "state", state, "final", final,
		"uptime_s", mono_s(v), "rpm", num(v->p.proc ? gw_process_levels_rpm(v->p.proc) : NAN),
		"alarm_state", overall_state(v), "source", src,
		"ring", "slots", (int)gw_ring_slots(v->p.ring),
		"used", (json_int_t)gw_ring_used(v->p.ring),
		"dropped_blocks", (json_int_t)(v->acq ? gw_acquire_dropped_blocks(v->acq) : 0),
		"dropped_at_stop", (json_int_t)v->dropped_at_stop,
		"dropped_at_reload", (json_int_t)v->dropped_at_reload,
		"processing", "blocks", (json_int_t)v->consumed,
		"results", (json_int_t)(v->p.proc ? gw_process_results(v->p.proc) : 0),
		"gaps", (json_int_t)v->analysis_gaps,
		"dropped_analysis_blocks", (json_int_t)v->analysis_dropped,
		"pipeline_gaps", (json_int_t)(v->p.proc ? gw_process_gaps(v->p.proc) : 0),
		"stalled", v->stalled,
		"latency_ms", "last", num(v->latency_last_s * 1e3), "max",
		num(v->latency_max_s * 1e3), "mean",
		num(v->latency_n ? v->latency_sum_s / (double)v->latency_n * 1e3 : 0),
		"publish", "alarm", (json_int_t)ps.published[GW_TOPIC_ALARM],
		"features", (json_int_t)ps.published[GW_TOPIC_FEATURES],
		"status", (json_int_t)ps.published[GW_TOPIC_STATUS],
		"errors", (json_int_t)ps.errors,
		"subscriptions", ps.subscriptions,
		"reload", "done", (json_int_t)v->reloads, "refused", (json_int_t)v->reloads_refused);

	if (st_msg)
		json_object_set_new(st_msg, "eventlog", elog);
	else
		json_decref(elog);
	json_t *pub = json_object_get(st_msg, "publish");
	json_t *ctl = gw_monitor_control_json(v->p.diag);

	/* the speed and state of the last levels interval: within a second of the start */
	json_object_set_new(st_msg, "operating_state", json_string(gw_opstate_name(
		v->p.proc ? gw_process_opstate(v->p.proc) : GW_OPSTATE_UNKNOWN)));
	json_object_set_new(st_msg, "speed_source", json_string(speed_source(v)));
	if (v->p.proc) {
		struct gw_analysis_speed sp;

		gw_process_speed(v->p.proc, &sp);
		json_object_set_new(st_msg, "tacho", json_pack("{s:s,s:o,s:o,s:b,s:o,s:o}", "state",
			gw_tacho_state_name(sp.tacho), "rpm", num(sp.tacho_rpm), "ok_s",
			num(sp.tacho_ok_s), "vibration_locked", sp.vibration_locked,
			"vibration_rpm", num(sp.vibration_rpm), "vibration_snr_db",
			num(sp.vibration_snr_db)));
	}
	json_object_set_new(json_object_get(st_msg, "processing"), "levels",
			    json_integer((json_int_t)(v->p.proc ? gw_process_levels(v->p.proc) : 0)));
	json_object_set_new(pub, "levels", json_integer((json_int_t)ps.published[GW_TOPIC_LEVELS]));

	/* what the publisher thread did with it, and what it refused of strangers */
	json_object_set_new(pub, "queue", json_pack("{s:i,s:I,s:{s:I,s:I,s:I}}", "slots",
		GW_PUB_QUEUE, "queued", (json_int_t)ps.queued, "dropped",
		"alarm", (json_int_t)ps.dropped[GW_TOPIC_ALARM],
		"features", (json_int_t)ps.dropped[GW_TOPIC_FEATURES],
		"status", (json_int_t)ps.dropped[GW_TOPIC_STATUS]));
	json_object_set_new(json_object_get(json_object_get(pub, "queue"), "dropped"), "levels",
			    json_integer((json_int_t)ps.dropped[GW_TOPIC_LEVELS]));
	json_object_set_new(pub, "refused_subscriptions", json_pack("{s:I,s:I,s:i}", "foreign",
		(json_int_t)ps.refused_foreign, "over_limit", (json_int_t)ps.refused_over_limit,
		"limit", GW_PUB_MAX_SUBSCRIPTIONS));
	json_object_set_new(pub, "connections", json_pack("{s:i,s:i,s:I,s:I,s:I,s:{s:I,s:I}}",
		"open", ps.peers_open, "limit", ps.peers_limit,
		"accepted", (json_int_t)ps.peers_accepted,
		"handshake_failed", (json_int_t)ps.handshake_failed,
		"accept_failed", (json_int_t)ps.accept_failed, "closed_all",
		"connections", (json_int_t)ps.closed_all[GW_PUB_CLOSED_CONNECTIONS],
		"refused_subscriptions", (json_int_t)ps.closed_all[GW_PUB_CLOSED_REFUSED]));
	/* CURVE handshakes (daemon/zap.h): admitted, and refused by the allowed list */
	json_object_set_new(pub, "curve", json_boolean(v->p.curve.enabled));
	json_object_set_new(pub, "auth_allowed",
			    json_integer((json_int_t)(v->zap ? gw_zap_allowed(v->zap) : 0)));
	json_object_set_new(pub, "auth_refused",
			    json_integer((json_int_t)(v->zap ? gw_zap_refused(v->zap) : 0)));
	if (ctl)
		json_object_set_new(st_msg, "control", ctl);
	/* the diagnosis' alarm state with its evidence over time (monitor.h) */
	json_object_set_new(st_msg, "diagnosis", gw_monitor_status_json(v->p.diag));
	json_object_set_new(st_msg, "history", gw_dhistory_status_json(v->p.hist));
	return st_msg;
}

static void send_status(struct svc *v, const char *state, bool final)
{
	json_t *m = status_json(v, state, final);

	/* the measurement time of the stream's position, as the other messages carry it; before
	 * a live stream has begun, the wall clock (which must not fix the stream's epoch) */
	json_object_set_new(m, "time_ms", json_integer((json_int_t)(
		v->have_epoch ? measured_ms(v, v->stream_time_s) : llround(gw_wall_now() * 1000))));
	gw_pub_send(v->p.pub, GW_TOPIC_STATUS, m);
	history_keep(v, "status", m, NULL);
	json_decref(m);
	v->last_status_ns = gw_now_ns();
	const double rpm = v->p.proc ? gw_process_levels_rpm(v->p.proc) : NAN;

	sd_notifyf(0, "STATUS=%s: state %s, %.1f rpm %s, %llu results, %llu gaps, %llu dropped",
		   state, overall_state(v), isfinite(rpm) ? rpm : 0.0,
		   gw_opstate_name(v->p.proc ? gw_process_opstate(v->p.proc) : GW_OPSTATE_UNKNOWN),
		   (unsigned long long)(v->p.proc ? gw_process_results(v->p.proc) : 0),
		   (unsigned long long)gw_source_stat_get(&v->p.src->stats, gaps),
		   (unsigned long long)(v->acq ? gw_acquire_dropped_blocks(v->acq) : 0));
}

static void record(struct svc *v, const char *event, const char *why)
{
	char wall[32];
	json_t *ev;

	gw_format_wall_time(gw_wall_now(), wall);
	ev = json_pack("{s:s,s:i,s:s,s:s,s:o,s:s}", "event", event, "schema", GW_SCHEMA_VERSION,
		       "machine", v->p.cfg->daemon.machine, "wall_time", wall, "stream_time_s",
		       num(v->stream_time_s), "alarm_state", overall_state(v));
	if (why)
		json_object_set_new(ev, "reason", json_string(why));
	if (!strcmp(event, "stop"))
		json_object_set_new(ev, "status", status_json(v, "stopped", true));
	if (!strcmp(event, "start") && gw_eventlog_repaired(v->p.log))
		json_object_set_new(ev, "repaired_bytes",
				    json_integer((json_int_t)gw_eventlog_repaired(v->p.log)));
	log_event(v, ev);
	json_decref(ev);
}

/* --- the loop ---------------------------------------------------------------------------- */

static int start_acquisition(struct svc *v)
{
	const bool lossless = v->p.cfg->source.type == GW_SOURCE_REPLAY ||
			      v->p.cfg->source.type == GW_SOURCE_CANDUMP
			      ? !v->p.cfg->source.realtime : false;
	int r = gw_acquire_start(v->p.src, v->p.ring, lossless,
				 (uint64_t)v->p.cfg->source.max_frames, &v->acq);

	if (r < 0)
		gw_log(LOG_ERR, "cannot start the acquisition thread: %s", strerror(-r));
	return r;
}

/* Stop the thread and count what it left in the ring. */
static uint64_t stop_acquisition(struct svc *v)
{
	uint64_t left = 0;

	if (!v->acq)
		return 0;
	gw_acquire_stop(v->acq);
	v->acq = NULL;
	while (gw_ring_read_slot(v->p.ring)) {
		left++;
		gw_ring_release(v->p.ring);
	}
	return left;
}

static void reload(struct svc *v)
{
	char err[GW_ERR_MAX] = "";
	struct gw_config *cfg = malloc(sizeof *cfg);
	struct pipeline np;
	int r;

	sd_notifyf(0, "RELOADING=1\nMONOTONIC_USEC=%llu\nSTATUS=reloading %s",
		   (unsigned long long)(gw_now_ns() / 1000), v->p.cfg->path);
	if (!cfg)
		return;
	r = gw_config_load(v->p.cfg->path, cfg, err);
	if (r == 0 && strcmp(cfg->daemon.user, v->p.cfg->daemon.user) != 0) {
		gw_errf(err, "%s: [daemon] user: changed from '%s' to '%s'; a new user takes a "
			"restart", cfg->path, v->p.cfg->daemon.user, cfg->daemon.user);
		r = -EINVAL;
	}
	if (r == 0) {
		const struct gw_source *old_src = v->p.src;
		/* a device may not open twice (ALSA hw): stop reading a source that changes */
		const bool src_same = same_config(&cfg->source, &v->p.cfg->source, sizeof cfg->source) &&
				      same_config(&cfg->can, &v->p.cfg->can, sizeof cfg->can);
		uint64_t left = src_same ? 0 : stop_acquisition(v);

		r = pipeline_build(v, &np, cfg, &v->p, err);
		cfg = NULL; /* the new pipeline's, or freed with it */
		if (r == 0) {
			if (np.src != old_src) {
				left += stop_acquisition(v);
				v->stream_time_s = 0; /* a new source starts a new stream */
				v->have_epoch = source_epoch(&np, &v->epoch_ms);
			}
			pipeline_free(&v->p, 0);
			v->p = np;
			v->reloads++;
			gw_log(LOG_INFO, "reloaded %s (machine %s)", v->p.cfg->path,
			       v->p.cfg->daemon.machine);
			wisdom_save(v);
		}
		v->dropped_at_reload += left;
		if (v->acquiring && !v->acq && start_acquisition(v) < 0)
			v->exit_status = 1;
	}
	if (r < 0) {
		v->reloads_refused++;
		gw_log(LOG_ERR, "reload refused, the running configuration stays: %s", err);
	}
	free(cfg);
	sd_notify(0, "READY=1");
	send_status(v, "running", false);
}

/* Take blocks from the ring; false when the input ended. */
static bool consume(struct svc *v)
{
	for (int i = 0; i < MAX_BLOCKS_PER_TURN; i++) {
		struct gw_block *b;

		if (v->stall_after && v->consumed >= v->stall_after) {
			v->stalled = true;
			return true;
		}
		b = gw_ring_read_slot(v->p.ring);
		if (!b)
			return true;
		if (!v->have_epoch && b->n_frames) {
			/* the wall clock when its last sample was in hand, less its stream time */
			const double taken_s = gw_wall_now() -
					       (double)(gw_now_ns() - b->acquired_ns) * 1e-9;

			v->epoch_ms = (int64_t)llround((taken_s - (double)(b->first_frame + b->n_frames) /
							v->p.src->rate) * 1000);
			v->have_epoch = true;
		}
		int r = gw_process_push(v->p.proc, b);

		if (r < 0)
			gw_log(LOG_ERR, "processing refused a block of %u frames: %s", b->n_frames,
			       strerror(-r));
		v->consumed++;
		struct gw_analysis_speed sp;

		if (v->p.proc)
			gw_process_speed(v->p.proc, &sp);
		if (gw_monitor_frames(v->p.diag, b, v->p.proc ? &sp : NULL))
			send_alarm(v, true, (double)(b->first_frame + b->n_frames) / v->p.src->rate);
		if (b->n_frames) {
			double t = (double)(b->first_frame + b->n_frames) / v->p.src->rate;

			if (t > v->stream_time_s)
				v->stream_time_s = t;
		}
		const bool end = b->end;

		gw_ring_release(v->p.ring);
		if (end)
			return false;
	}
	return true;
}

static void on_tick(struct svc *v)
{
	const uint64_t now = gw_now_ns();
	uint64_t ticks;

	if (read(v->tfd, &ticks, sizeof ticks) < 0)
		return;
	gw_monitor_control_tick(v->p.diag, now);
	/* a failing event log (a full disk) is tried again every second, so that it says it
	 * works again (and how much it lost) without waiting for the next event */
	if (gw_eventlog_lost_pending(v->p.log) && now - v->last_log_retry_ns >= 1000000000ull)
		resume_log(v);
	if (now - v->last_status_ns >= (uint64_t)(v->p.cfg->publish.status_interval_s * 1e9))
		send_status(v, "running", false);
	if (now - v->last_alarm_ns >= (uint64_t)(v->p.cfg->publish.alarm_repeat_s * 1e9))
		send_alarm(v, false, v->stream_time_s);
	/* the watchdog is fed only while processing keeps up: data waiting in the ring that
	 * is not being consumed means a stalled pipeline, which systemd should restart */
	if (v->watchdog_ns && now - v->last_watchdog_ns >= v->watchdog_ns / 2) {
		if (v->consumed != v->blocks_at_watchdog || gw_ring_used(v->p.ring) == 0) {
			sd_notify(0, "WATCHDOG=1");
			v->last_watchdog_ns = now;
			v->blocks_at_watchdog = v->consumed;
		}
	}
}

/* Returns false to stop. */
static bool on_signal(struct svc *v)
{
	struct signalfd_siginfo si;

	if (read(v->sfd, &si, sizeof si) != sizeof si)
		return true;
	if (si.ssi_signo == SIGHUP) {
		reload(v);
		return true;
	}
	gw_log(LOG_INFO, "%s: stopping", strsignal((int)si.ssi_signo));
	return false;
}

static int wait_for_subscriber(struct svc *v)
{
	const uint64_t until = gw_now_ns() + (uint64_t)(v->p.cfg->publish.wait_for_subscriber_s * 1e9);

	/* the publisher thread applies subscriptions: look at its count every 20 ms */
	while (gw_pub_subscriptions(v->p.pub) == 0) {
		struct pollfd sig = { .fd = v->sfd, .events = POLLIN };
		const uint64_t now = gw_now_ns();

		if (now >= until) {
			gw_log(LOG_NOTICE, "no subscriber after %g s, starting anyway",
			       v->p.cfg->publish.wait_for_subscriber_s);
			return 0;
		}
		/* nothing can stall yet: a wait longer than WatchdogSec must not end in SIGABRT */
		if (v->watchdog_ns && now - v->last_watchdog_ns >= v->watchdog_ns / 2) {
			sd_notify(0, "WATCHDOG=1");
			v->last_watchdog_ns = now;
		}
		if (poll(&sig, 1, 20) < 0 && errno != EINTR)
			return -errno;
		if (sig.revents && !on_signal(v))
			return -ECANCELED;
	}
	return 0;
}

static int setup_fds(struct svc *v)
{
	sigset_t mask;
	struct itimerspec its = { .it_interval = { 0, (long)TICK_NS }, .it_value = { 0, (long)TICK_NS } };

	sigemptyset(&mask);
	sigaddset(&mask, SIGTERM);
	sigaddset(&mask, SIGINT);
	sigaddset(&mask, SIGHUP);
	/* blocked before any thread starts, so that only the signalfd sees them */
	if (pthread_sigmask(SIG_BLOCK, &mask, NULL) != 0)
		return -EINVAL;
	signal(SIGPIPE, SIG_IGN);
	v->sfd = signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
	v->tfd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
	if (v->sfd < 0 || v->tfd < 0 || timerfd_settime(v->tfd, 0, &its, NULL) < 0)
		return -errno;
	return 0;
}

int gw_service_run(const char *path)
{
	struct svc *v = calloc(1, sizeof *v);
	struct gw_config *cfg = malloc(sizeof *cfg);
	char err[GW_ERR_MAX] = "";
	const char *stall = getenv("GEARWATCHD_TEST_STALL_AFTER_BLOCKS");
	uint64_t usec = 0;
	int status = 1;

	if (!v || !cfg) {
		free(v);
		free(cfg);
		return 1;
	}
	v->sfd = v->tfd = -1;
	v->start_ns = gw_now_ns();
	gw_log_init();
	if (gw_config_load(path, cfg, err) < 0) {
		gw_log(LOG_ERR, "%s", err);
		goto out;
	}
	/* before any input, socket or file is opened: all of them then belong to that user */
	if (gw_privdrop_apply(cfg->daemon.user, cfg->state_directory, err) < 0) {
		gw_log(LOG_ERR, "%s: %s", path, err);
		goto out;
	}
	if (geteuid() == 0)
		gw_log(LOG_WARNING, "%s: running as root; set [daemon] user to the account to "
		       "become (the systemd unit runs it as a dynamic user)", path);
	if (setup_fds(v) < 0) {
		gw_log(LOG_ERR, "cannot set up signals and timers: %s", strerror(errno));
		goto out;
	}
	v->zctx = zmq_ctx_new();
	if (!v->zctx) {
		gw_log(LOG_ERR, "cannot create the ZeroMQ context");
		goto out;
	}
	wisdom_load(v, cfg->state_directory);
	status = pipeline_build(v, &v->p, cfg, NULL, err);
	cfg = NULL; /* the pipeline's, or freed with it */
	if (status < 0) {
		status = 1;
		gw_log(LOG_ERR, "%s", err);
		goto out;
	}
	status = 1;
	wisdom_save(v);
	v->have_epoch = source_epoch(&v->p, &v->epoch_ms);
	if (v->p.hist)
		gw_log(LOG_INFO, "history in %s, measurement times %s", gw_dhistory_path(v->p.hist),
		       v->p.cfg->source.start_time[0] ? "from [source] start_time" :
		       v->p.src->has_start ? v->p.src->start_from : "from the wall clock");
	if (stall)
		v->stall_after = strtoull(stall, NULL, 10);
	if (sd_watchdog_enabled(0, &usec) > 0)
		v->watchdog_ns = usec * 1000;
	gw_log(LOG_INFO, "%s: %s source, %g Hz x %d channels, publishing on %s, events in %s",
	       path, v->p.src->ops->name, v->p.src->rate, v->p.src->channels,
	       gw_pub_endpoint(v->p.pub), gw_eventlog_path(v->p.log));
	char warning[GW_ERR_MAX];

	tacho_warning(v->p.cfg, v->p.full_scale_v, warning);
	if (warning[0])
		gw_log(LOG_WARNING, "%s", warning);
	if (gw_eventlog_repaired(v->p.log))
		gw_log(LOG_WARNING, "%s ended in a torn line (a crash while writing it): cut %llu "
		       "bytes back to the last complete line", gw_eventlog_path(v->p.log),
		       (unsigned long long)gw_eventlog_repaired(v->p.log));
	json_t *last_alarm = gw_eventlog_last_alarm(v->p.log);
	const enum gw_level restored = gw_monitor_restore_ack(v->p.diag, last_alarm);

	json_decref(last_alarm);
	if (restored)
		gw_log(LOG_NOTICE, "the event log's last alarm was acknowledged at %s: a raise to "
		       "that level comes up acknowledged", gw_level_name(restored));
	record(v, "start", NULL);
	sd_notify(0, "READY=1");
	send_status(v, "waiting", false);
	if (v->p.cfg->publish.wait_for_subscriber_s > 0 && wait_for_subscriber(v) < 0) {
		status = 0;
		record(v, "stop", "signal while waiting for a subscriber");
		goto out;
	}
	if (start_acquisition(v) < 0)
		goto out;
	v->acquiring = true;
	send_alarm(v, false, v->stream_time_s);

	bool running = true;

	v->exit_status = 0;
	while (running && v->exit_status == 0) {
		/* nothing of the network here: the publisher and ZAP threads have the sockets */
		struct pollfd items[4] = {
			{ .fd = v->sfd, .events = POLLIN },
			{ .fd = v->tfd, .events = POLLIN },
			{ .fd = gw_ring_data_fd(v->p.ring), .events = POLLIN },
			{ .fd = gw_monitor_control_fd(v->p.diag), .events = POLLIN },
		};
		const nfds_t n_items = items[3].fd >= 0 ? 4 : 3;
		const int timeout = (!v->stalled && gw_ring_used(v->p.ring)) ? 0 : -1;

		if (poll(items, n_items, timeout) < 0) {
			if (errno == EINTR)
				continue;
			gw_log(LOG_ERR, "poll: %s", strerror(errno));
			v->exit_status = 1;
			break;
		}
		if (n_items > 3 && items[3].revents) {
			gw_monitor_control_readable(v->p.diag);
			if (gw_monitor_take_pending(v->p.diag))
				send_alarm(v, true, v->stream_time_s);
		}
		if (items[2].revents)
			gw_ring_clear_fd(gw_ring_data_fd(v->p.ring));
		if (!consume(v)) {
			v->ended = true;
			running = false;
		}
		if (items[1].revents)
			on_tick(v);
		if (items[0].revents && !on_signal(v))
			running = false;
	}
	sd_notify(0, "STOPPING=1");
	const char *failure = v->acq ? gw_acquire_error(v->acq) : NULL;
	char why[GW_ERR_MAX + 32];

	if (failure) {
		gw_log(LOG_ERR, "%s", failure);
		snprintf(why, sizeof why, "input error: %s", failure);
		v->exit_status = 1;
	} else {
		snprintf(why, sizeof why, "%s", v->ended ? "end of input" : "signal");
	}
	v->dropped_at_stop = stop_acquisition(v);
	if (v->dropped_at_stop)
		gw_log(LOG_NOTICE, "%llu blocks left unprocessed at stop",
		       (unsigned long long)v->dropped_at_stop);
	send_alarm(v, false, v->stream_time_s);
	send_status(v, "stopped", true);
	record(v, "stop", why);
	gw_log(LOG_INFO, "stopped (%s) after %.3f s of stream, %llu results", why,
	       v->stream_time_s, (unsigned long long)gw_process_results(v->p.proc));
	status = v->exit_status;
out:
	stop_acquisition(v);
	pipeline_free(&v->p, LINGER_MS);
	gw_zap_stop(v->zap);
	if (v->zctx)
		zmq_ctx_term(v->zctx);
	if (v->sfd >= 0)
		close(v->sfd);
	if (v->tfd >= 0)
		close(v->tfd);
	free(cfg);
	json_decref(v->feature_units);
	json_decref(v->level_units);
	gw_fftwisdom_free(v->wisdom);
	free(v);
	return status;
}

int gw_service_check_config(const char *path)
{
	struct gw_config *cfg = malloc(sizeof *cfg);
	struct gw_featref *bl = NULL;
	struct gw_alarms *al = NULL;
	struct gw_monitor *dg = NULL;
	struct gw_zap_cfg curve = { 0 };
	char err[GW_ERR_MAX] = "", warning[GW_ERR_MAX];
	struct gw_source *src = malloc(sizeof *src);
	bool integer_recording = false;
	int status = 1;

	if (!cfg || !src) {
		free(cfg);
		free(src);
		return 1;
	}
	if (gw_config_load(path, cfg, err) < 0)
		goto out;
	/* what a live source would read, without opening its device */
	gw_source_init(src, cfg);
	src->channels = cfg->source.channels;
	if (gw_privdrop_check(cfg->daemon.user, err) < 0) {
		char what[GW_ERR_MAX];

		snprintf(what, sizeof what, "%s", err);
		gw_errf(err, "%s: %s", path, what);
		goto out;
	}
	switch (cfg->source.type) {
	case GW_SOURCE_REPLAY:
	case GW_SOURCE_CANDUMP:
		if (!cfg->source.path[0]) {
			gw_errf(err, "%s: [source] path: required for type = %s", path,
				 gw_source_type_name(cfg->source.type));
			goto out;
		}
		/* replay files are opened to check them: that needs no device */
		if (cfg->source.type == GW_SOURCE_REPLAY) {
			free(src);
			src = NULL;
			if (open_source(cfg, &src, err) < 0)
				goto out;
			if (src->map_from_sidecar)
				gw_config_set_map(cfg, &src->map);
			integer_recording = src->integer_samples;
			src->ops->close(src);
		} else if (access(cfg->source.path, R_OK) < 0) {
			gw_errf(err, "%s: [source] path: cannot read %s: %s", path,
				 cfg->source.path, strerror(errno));
			goto out;
		}
		break;
	case GW_SOURCE_CAN:
	case GW_SOURCE_ALSA:
		break;
	}
	if (cfg->source.type == GW_SOURCE_CAN || cfg->source.type == GW_SOURCE_CANDUMP) {
		struct gw_can_decoder *d;

		if (gw_can_decoder_new(&src->can, &d, err) < 0)
			goto out;
		gw_can_decoder_free(d);
	}
	if (check_channels(cfg, src, src->channels, err) < 0)
		goto out;
	if (cfg->baseline_path[0] && gw_featref_load(cfg->baseline_path, &bl, err) < 0)
		goto out;
	if (gw_alarms_new(cfg, bl, &al, err) < 0)
		goto out;
	if (gw_monitor_new(cfg, src->rate > 0 ? src->rate : cfg->source.rate, src->channels,
			   gw_config_full_scale_v(cfg, integer_recording), false, &dg, err) < 0)
		goto out;
	if (gw_zap_cfg_load(&cfg->publish, &curve, err) < 0)
		goto out;
	tacho_warning(cfg, gw_config_full_scale_v(cfg, integer_recording), warning);
	if (warning[0])
		fprintf(stderr, "warning: %s\n", warning);
	status = 0;
out:
	if (status)
		fprintf(stderr, "%s\n", err);
	else
		printf("%s: configuration OK\n", path);
	free(src);
	gw_alarms_free(al);
	gw_monitor_free(dg);
	gw_featref_free(bl);
	gw_zap_cfg_clear(&curve);
	free(cfg);
	return status;
}
