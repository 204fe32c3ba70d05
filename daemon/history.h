/* The history writer of gearwatchd: a thread of its own that owns the history database
 * (common/io/history.h) and writes what the main thread hands it, so that processing never
 * waits on the disk.
 *
 * The main thread gives copies: every message it publishes (gw_dhistory_message, beside
 * gw_pub_send: features, alarm, status, levels, any later kind), each analysis block's order
 * spectra (gw_dhistory_spectra) and the order-map rows (gw_dhistory_map_row). They wait in a
 * bounded queue (GW_DHISTORY_QUEUE_ITEMS items, GW_DHISTORY_QUEUE_BYTES bytes); with the
 * queue full an item is dropped and counted, never waited for. The thread writes the queue
 * every [history] batch_ms in one transaction, runs the retention every minute, and opens
 * the database itself (retried every 5 s when it cannot), so that a broken history never
 * stops the monitoring. A failed batch (a full disk) is rolled back whole, counted in errors
 * and its items in dropped; the next batch tries again. gw_dhistory_stop writes what is
 * queued before it returns. A kill -9 loses the batch being gathered, nothing committed.
 *
 * Every function takes NULL (no history: [history] enabled = false or an empty path) and
 * then does nothing. */
#ifndef GW_DHISTORY_H
#define GW_DHISTORY_H

#include <jansson.h>
#include <stdbool.h>
#include <stdint.h>

#include "conf/config.h"
#include "dsp/analysis.h"

#define GW_DHISTORY_QUEUE_ITEMS 4096
#define GW_DHISTORY_QUEUE_BYTES (64u << 20)
#define GW_DHISTORY_RETRY_MS 5000         /* a database that would not open */
#define GW_DHISTORY_RETAIN_MS 60000       /* retention passes */

struct gw_dhistory;

/* Start the thread for the database at path (gw_config_history_path) with cfg's retention;
 * *out NULL when path is "" (no history). Fails only when the thread cannot start. */
int gw_dhistory_start(const char *path, const struct gw_history_cfg *cfg,
		      struct gw_dhistory **out, char err[GW_ERR_MAX]);
/* Write what is queued, close the database, join the thread. */
void gw_dhistory_stop(struct gw_dhistory *d);

/* A reload that keeps the database: the new retention and batch_ms. */
void gw_dhistory_configure(struct gw_dhistory *d, const struct gw_history_cfg *cfg);
const char *gw_dhistory_path(const struct gw_dhistory *d);

/* A copy of msg (as published, header included) of kind, measured at t_ms; units: name ->
 * unit of the numbers of msg[kind] (may be NULL), copied too. */
void gw_dhistory_message(struct gw_dhistory *d, const char *kind, const json_t *msg,
			 const json_t *units, int64_t t_ms);
/* The block order spectrum of every accelerometer of r, measured at t_ms. */
void gw_dhistory_spectra(struct gw_dhistory *d, const char *machine,
			 const struct gw_analysis_result *r, int64_t t_ms);
/* An order-map row of the first accelerometer covering [t_start_ms, t_end_ms]. */
void gw_dhistory_map_row(struct gw_dhistory *d, const char *machine,
			 const struct gw_analysis_map_row *row, int64_t t_start_ms,
			 int64_t t_end_ms);

/* {"path", "ok", "queued", "written", "dropped", "errors", "last_error", "size_bytes",
 * "deleted_by_age", "deleted_for_size"} for the status message; JSON null for NULL. */
json_t *gw_dhistory_status_json(struct gw_dhistory *d);

/* CPU seconds the thread used so far (benchmarks). */
double gw_dhistory_cpu_s(struct gw_dhistory *d);

#endif
