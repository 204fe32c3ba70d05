#define _GNU_SOURCE /* pthread_setname_np */
#include "history.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/clock.h"
#include "io/history.h"
#include "log.h"

enum item_kind { ITEM_MESSAGE, ITEM_SPECTRA, ITEM_MAP };

struct spectrum {
	char sensor[32];
	size_t n;
	float *amp;                  /* into the item's block */
};

struct item {
	struct item *next;
	enum item_kind kind;
	size_t bytes;                /* what it counts against the queue's bound */
	int64_t t_ms, t_start_ms;
	char machine[32];
	char msg_kind[16];
	json_t *msg, *units;         /* ITEM_MESSAGE */
	uint64_t block;              /* ITEM_SPECTRA */
	double rpm, order_step;
	size_t n_spectra;
	float *amp_block;            /* the amplitudes of every spectrum below */
	struct spectrum spectra[];   /* ITEM_SPECTRA: one per accelerometer; ITEM_MAP: one */
};

struct gw_dhistory {
	char path[4096];
	pthread_t thread;
	pthread_mutex_t lock;
	pthread_cond_t wake;
	/* under lock */
	struct item *head, *tail;
	size_t queued, queued_bytes;
	bool stop;
	struct gw_history_cfg cfg;
	uint64_t written, dropped, errors, deleted_age, deleted_size, size_bytes;
	bool ok;
	char last_error[GW_ERR_MAX];
	clockid_t cpu_clock;
	bool have_cpu_clock;
};

static void item_free(struct item *it)
{
	if (!it)
		return;
	json_decref(it->msg);
	json_decref(it->units);
	free(it->amp_block);
	free(it);
}

static void retention_of(const struct gw_history_cfg *c, struct gw_history_retention *r)
{
	const double day = 86400000.0;

	memset(r, 0, sizeof *r);
	r->raw_ms = (int64_t)(c->raw_days * day);
	r->minute_ms = (int64_t)(c->minute_days * day);
	r->hour_ms = (int64_t)(c->hour_days * day);
	r->spectra_ms = (int64_t)(c->spectra_days * day);
	r->spectra_count = (uint64_t)c->spectra_count;
	r->spectra_all_ms = (int64_t)(c->spectra_all_hours * 3600000.0);
	r->spectra_every_ms = (int64_t)(c->spectra_every_min * 60000.0);
	r->max_bytes = (uint64_t)(c->max_mb * 1048576.0);
}

/* --- the main thread's side --------------------------------------------------------------- */

static void push(struct gw_dhistory *d, struct item *it)
{
	pthread_mutex_lock(&d->lock);
	if (d->queued >= GW_DHISTORY_QUEUE_ITEMS || d->queued_bytes + it->bytes > GW_DHISTORY_QUEUE_BYTES) {
		d->dropped++;
		pthread_mutex_unlock(&d->lock);
		item_free(it);
		return;
	}
	if (d->tail)
		d->tail->next = it;
	else
		d->head = it;
	d->tail = it;
	d->queued++;
	d->queued_bytes += it->bytes;
	pthread_cond_signal(&d->wake);
	pthread_mutex_unlock(&d->lock);
}

static void count_lost(struct gw_dhistory *d)
{
	pthread_mutex_lock(&d->lock);
	d->dropped++;
	pthread_mutex_unlock(&d->lock);
}

void gw_dhistory_message(struct gw_dhistory *d, const char *kind, const json_t *msg,
			 const json_t *units, int64_t t_ms)
{
	struct item *it;

	if (!d)
		return;
	it = calloc(1, sizeof *it);
	if (!it) {
		count_lost(d);
		return;
	}
	it->kind = ITEM_MESSAGE;
	it->t_ms = t_ms;
	snprintf(it->msg_kind, sizeof it->msg_kind, "%s", kind);
	/* deep copies: the thread must not share reference counts with the main thread */
	it->msg = json_deep_copy(msg);
	it->units = units ? json_deep_copy(units) : NULL;
	if (!it->msg || (units && !it->units)) {
		item_free(it);
		count_lost(d);
		return;
	}
	it->bytes = sizeof *it + 64 * json_object_size(json_object_get(msg, kind)) + 1024;
	push(d, it);
}

static struct item *spectra_item(size_t n_spectra, const size_t *bins)
{
	size_t floats = 0;

	for (size_t i = 0; i < n_spectra; i++)
		floats += bins[i];
	const size_t head = sizeof(struct item) + n_spectra * sizeof(struct spectrum);
	struct item *it = calloc(1, head);

	if (!it)
		return NULL;
	it->amp_block = malloc((floats ? floats : 1) * sizeof(float));
	if (!it->amp_block) {
		free(it);
		return NULL;
	}
	float *amp = it->amp_block;

	it->n_spectra = n_spectra;
	it->bytes = head + floats * sizeof(float);
	for (size_t i = 0; i < n_spectra; i++) {
		it->spectra[i].n = bins[i];
		it->spectra[i].amp = amp;
		amp += bins[i];
	}
	return it;
}

void gw_dhistory_spectra(struct gw_dhistory *d, const char *machine,
			 const struct gw_analysis_result *r, int64_t t_ms)
{
	size_t bins[GW_MAX_SENSORS];
	struct item *it;

	if (!d || !r->n_accel)
		return;
	const size_t n = r->n_accel < GW_MAX_SENSORS ? r->n_accel : GW_MAX_SENSORS;

	for (size_t i = 0; i < n; i++)
		bins[i] = r->accel[i].n_order_bins;
	it = spectra_item(n, bins);
	if (!it) {
		count_lost(d);
		return;
	}
	it->kind = ITEM_SPECTRA;
	it->t_ms = t_ms;
	snprintf(it->machine, sizeof it->machine, "%s", machine);
	it->block = r->block;
	it->rpm = r->rpm_mean;
	it->order_step = r->order_step;
	for (size_t i = 0; i < n; i++) {
		struct spectrum *s = &it->spectra[i];

		snprintf(s->sensor, sizeof s->sensor, "%s", r->accel[i].name);
		for (size_t k = 0; k < s->n; k++)
			s->amp[k] = (float)r->accel[i].order_amp[k];
	}
	push(d, it);
}

void gw_dhistory_map_row(struct gw_dhistory *d, const char *machine,
			 const struct gw_analysis_map_row *row, int64_t t_start_ms,
			 int64_t t_end_ms)
{
	struct item *it;

	if (!d || !row->n_bins)
		return;
	it = spectra_item(1, &row->n_bins);
	if (!it) {
		count_lost(d);
		return;
	}
	it->kind = ITEM_MAP;
	it->t_ms = t_end_ms;
	it->t_start_ms = t_start_ms;
	snprintf(it->machine, sizeof it->machine, "%s", machine);
	it->rpm = row->rpm;
	it->order_step = row->order_step;
	for (size_t k = 0; k < row->n_bins; k++)
		it->spectra[0].amp[k] = (float)row->amp[k];
	push(d, it);
}

json_t *gw_dhistory_status_json(struct gw_dhistory *d)
{
	json_t *j;

	if (!d)
		return json_null();
	pthread_mutex_lock(&d->lock);
	j = json_pack("{s:s,s:b,s:I,s:I,s:I,s:I,s:o,s:I,s:I,s:I}", "path", d->path, "ok", d->ok,
		      "queued", (json_int_t)d->queued, "written", (json_int_t)d->written,
		      "dropped", (json_int_t)d->dropped, "errors", (json_int_t)d->errors,
		      "last_error", d->last_error[0] ? json_string(d->last_error) : json_null(),
		      "size_bytes", (json_int_t)d->size_bytes,
		      "deleted_by_age", (json_int_t)d->deleted_age,
		      "deleted_for_size", (json_int_t)d->deleted_size);
	pthread_mutex_unlock(&d->lock);
	return j;
}

void gw_dhistory_configure(struct gw_dhistory *d, const struct gw_history_cfg *cfg)
{
	if (!d)
		return;
	pthread_mutex_lock(&d->lock);
	d->cfg = *cfg;
	pthread_cond_signal(&d->wake);
	pthread_mutex_unlock(&d->lock);
}

const char *gw_dhistory_path(const struct gw_dhistory *d)
{
	return d ? d->path : "";
}

double gw_dhistory_cpu_s(struct gw_dhistory *d)
{
	struct timespec ts;

	if (!d || !d->have_cpu_clock || clock_gettime(d->cpu_clock, &ts) < 0)
		return 0;
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* --- the thread ---------------------------------------------------------------------------- */

static int write_item(struct gw_history *h, const struct item *it, char err[GW_ERR_MAX])
{
	int r = 0;

	switch (it->kind) {
	case ITEM_MESSAGE:
		return gw_history_add_message(h, it->msg_kind, it->msg, it->units, it->t_ms, NULL, err);
	case ITEM_SPECTRA:
		for (size_t i = 0; i < it->n_spectra && r == 0; i++)
			r = gw_history_add_spectrum(h, it->machine, it->spectra[i].sensor, it->t_ms,
						    it->block, it->rpm, it->order_step, it->spectra[i].n,
						    it->spectra[i].amp, err);
		return r;
	case ITEM_MAP:
		return gw_history_add_map_row(h, it->machine, it->t_start_ms, it->t_ms, it->rpm,
					      it->order_step, it->spectra[0].n, it->spectra[0].amp,
					      NULL, err);
	}
	return -EINVAL;
}

static void deadline_in(struct timespec *ts, long ms)
{
	clock_gettime(CLOCK_MONOTONIC, ts);
	ts->tv_sec += ms / 1000;
	ts->tv_nsec += (ms % 1000) * 1000000L;
	if (ts->tv_nsec >= 1000000000L) {
		ts->tv_sec++;
		ts->tv_nsec -= 1000000000L;
	}
}

/* An error of the thread: counted, kept for the status, logged when it is a new one. */
static void failed(struct gw_dhistory *d, const char *err, uint64_t lost)
{
	bool was_ok;

	pthread_mutex_lock(&d->lock);
	was_ok = d->ok || strcmp(d->last_error, err) != 0;
	d->ok = false;
	d->errors++;
	d->dropped += lost;
	snprintf(d->last_error, sizeof d->last_error, "%s", err);
	pthread_mutex_unlock(&d->lock);
	if (was_ok)
		gw_log(LOG_ERR, "history: %s (%llu items lost; monitoring goes on, writing is tried "
		       "again)", err, (unsigned long long)lost);
}

static void succeeded(struct gw_dhistory *d, uint64_t written, uint64_t size)
{
	bool was_failing;

	pthread_mutex_lock(&d->lock);
	was_failing = !d->ok && d->errors;
	d->ok = true;
	d->written += written;
	d->size_bytes = size;
	pthread_mutex_unlock(&d->lock);
	if (was_failing)
		gw_log(LOG_NOTICE, "history: %s is written again", d->path);
}

static void *run(void *arg)
{
	struct gw_dhistory *d = arg;
	struct gw_history *h = NULL;
	char err[GW_ERR_MAX];
	uint64_t next_open_ns = 0, next_retain_ns = 0;

	/* by the thread itself: naming another thread writes /proc/self/task/TID/comm */
	(void)pthread_setname_np(pthread_self(), "gw-history");

	for (;;) {
		struct timespec until;
		struct gw_history_cfg cfg;
		struct item *batch;
		bool stopping;
		size_t n = 0;

		pthread_mutex_lock(&d->lock);
		/* sleep until something is queued, the retention is due or the open is retried
		 * (looked at once a second) */
		const uint64_t wake_ns = h ? next_retain_ns : next_open_ns;

		while (!d->head && !d->stop && gw_now_ns() < wake_ns) {
			deadline_in(&until, 1000);
			pthread_cond_timedwait(&d->wake, &d->lock, &until);
		}
		/* then gather for batch_ms, so that a batch is one transaction of many rows */
		deadline_in(&until, d->cfg.batch_ms);
		while (d->head && !d->stop)
			if (pthread_cond_timedwait(&d->wake, &d->lock, &until) == ETIMEDOUT)
				break;
		batch = d->head;
		d->head = d->tail = NULL;
		d->queued = d->queued_bytes = 0;
		stopping = d->stop;
		cfg = d->cfg;
		pthread_mutex_unlock(&d->lock);

		for (const struct item *it = batch; it; it = it->next)
			n++;
		if (!h && (gw_now_ns() >= next_open_ns || stopping)) {
			if (gw_history_open(d->path, GW_HISTORY_WRITE, &h, err) < 0) {
				h = NULL;
				next_open_ns = gw_now_ns() + GW_DHISTORY_RETRY_MS * 1000000ull;
				failed(d, err, n);
				n = 0;
			} else {
				gw_log(LOG_INFO, "history: writing %s", d->path);
				next_retain_ns = 0;
			}
		} else if (!h && n) {
			pthread_mutex_lock(&d->lock);
			d->dropped += n;
			pthread_mutex_unlock(&d->lock);
			n = 0;
		}
		if (h && n) {
			int r = gw_history_begin(h, err);

			for (const struct item *it = batch; it && r == 0; it = it->next)
				r = write_item(h, it, err);
			if (r == 0)
				r = gw_history_commit(h, err);
			else
				gw_history_rollback(h);
			if (r < 0)
				failed(d, err, n);
			else
				succeeded(d, n, gw_history_file_bytes(h));
		}
		while (batch) {
			struct item *next = batch->next;

			item_free(batch);
			batch = next;
		}
		if (h && gw_now_ns() >= next_retain_ns) {
			struct gw_history_retention ret;
			struct gw_history_retain_stats st = { 0 };

			retention_of(&cfg, &ret);
			next_retain_ns = gw_now_ns() + GW_DHISTORY_RETAIN_MS * 1000000ull;
			if (gw_history_retain(h, &ret, 0, &st, err) < 0) {
				failed(d, err, 0);
			} else {
				pthread_mutex_lock(&d->lock);
				d->deleted_age += st.points + st.minutes + st.hours + st.spectra + st.map_rows;
				d->deleted_size += st.size_points + st.size_spectra + st.size_map_rows;
				d->size_bytes = gw_history_file_bytes(h);
				pthread_mutex_unlock(&d->lock);
				if (st.over_size)
					gw_log(LOG_WARNING, "history: %s holds more than [history] max_mb "
					       "= %g with every raw row gone (rollups and alarms stay)",
					       d->path, cfg.max_mb);
			}
		}
		if (stopping) {
			pthread_mutex_lock(&d->lock);
			const bool more = d->head != NULL;

			pthread_mutex_unlock(&d->lock);
			if (!more)
				break;
		}
	}
	gw_history_close(h);
	return NULL;
}

int gw_dhistory_start(const char *path, const struct gw_history_cfg *cfg,
		      struct gw_dhistory **out, char err[GW_ERR_MAX])
{
	struct gw_dhistory *d;
	pthread_condattr_t ca;
	int r;

	*out = NULL;
	if (!path[0])
		return 0;
	d = calloc(1, sizeof *d);
	if (!d)
		return -ENOMEM;
	snprintf(d->path, sizeof d->path, "%s", path);
	d->cfg = *cfg;
	d->ok = true;
	pthread_mutex_init(&d->lock, NULL);
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&d->wake, &ca);
	pthread_condattr_destroy(&ca);
	r = -pthread_create(&d->thread, NULL, run, d);
	if (r < 0) {
		gw_errf(err, "%s: cannot start the history thread: %s", path, strerror(-r));
		pthread_cond_destroy(&d->wake);
		pthread_mutex_destroy(&d->lock);
		free(d);
		return r;
	}
	d->have_cpu_clock = pthread_getcpuclockid(d->thread, &d->cpu_clock) == 0;
	*out = d;
	return 0;
}

void gw_dhistory_stop(struct gw_dhistory *d)
{
	if (!d)
		return;
	pthread_mutex_lock(&d->lock);
	d->stop = true;
	pthread_cond_signal(&d->wake);
	pthread_mutex_unlock(&d->lock);
	pthread_join(d->thread, NULL);
	while (d->head) {
		struct item *next = d->head->next;

		item_free(d->head);
		d->head = next;
	}
	pthread_cond_destroy(&d->wake);
	pthread_mutex_destroy(&d->lock);
	free(d);
}
