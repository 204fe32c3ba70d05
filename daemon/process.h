/* The processing stage: acquisition blocks in, analysis results (common/dsp/analysis.h) and
 * levels every [analysis] levels_interval_s of stream (common/dsp/levels.h) out.
 *
 * A block flagged gap_before restarts angle tracking (gw_analysis_gap) before its frames go
 * in, so that a gap never bends the order tracking. Every finished analysis block is handed
 * to emit, synchronously, with the latency of its last sample: the monotonic time from when
 * that sample was taken (the block's acquisition time minus the samples after it) to now.
 * Every finished levels interval goes to emit_levels the same way. The levels count their
 * intervals from the stream's frame 0 (the blocks' first_frame), so a reload's new processing
 * goes on with the same boundaries.
 * With map (may be NULL) the analysis also makes order-map rows, for the history. */
#ifndef GW_PROCESS_H
#define GW_PROCESS_H

#include <stdint.h>

#include "dsp/analysis.h"
#include "source.h"

typedef void (*gw_process_emit_fn)(const struct gw_analysis_result *r, double latency_s,
				   void *user);
typedef void (*gw_process_levels_fn)(const struct gw_levels_result *r, double latency_s,
				     void *user);
/* An order-map row (dsp/analysis.h on_map: GW_PROCESS_MAP_CARRIER_REVS carrier revolutions
 * of the first accelerometer), stream times made absolute like the results'. */
typedef void (*gw_process_map_fn)(const struct gw_analysis_map_row *row, void *user);
#define GW_PROCESS_MAP_CARRIER_REVS 4

struct gw_process;

/* cfg: the effective configuration (channel map after a sidecar), its channels checked
 * against the source's by the caller. -EINVAL with err. */
int gw_process_new(const struct gw_config *cfg, double rate_hz, int channels,
		   gw_process_emit_fn emit, gw_process_levels_fn emit_levels,
		   gw_process_map_fn map, void *user, struct gw_process **out,
		   char err[GW_ERR_MAX]);
void gw_process_free(struct gw_process *p);

int gw_process_push(struct gw_process *p, const struct gw_block *b);

/* A reload's new processing after old: block numbers and counts go on from old's. Stream
 * times are those of the blocks pushed (the first one's first_frame), new or not. */
void gw_process_continue(struct gw_process *p, const struct gw_process *old);

uint64_t gw_process_blocks(const struct gw_process *p);  /* acquisition blocks in */
uint64_t gw_process_results(const struct gw_process *p); /* analysis blocks out */
uint64_t gw_process_gaps(const struct gw_process *p);
double gw_process_rpm(const struct gw_process *p);       /* of the last result, 0 before */
/* Of the last levels interval: its rpm (NaN when unknown and before the first), its state */
double gw_process_levels_rpm(const struct gw_process *p);
enum gw_opstate gw_process_opstate(const struct gw_process *p);
uint64_t gw_process_levels(const struct gw_process *p);  /* levels intervals out */
/* The analysis' speed source and the tacho's health (dsp/analysis.h), as of the last block
 * pushed. While the tacho is dead (not ok, and not a stopped machine) the levels' rpm is the
 * vibration tracker's when it is locked, else unknown. */
void gw_process_speed(const struct gw_process *p, struct gw_analysis_speed *out);

#endif
