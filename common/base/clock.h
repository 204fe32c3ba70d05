/* The two clocks gearwatch reads: the monotonic one for intervals, latencies and pacing (it
 * never jumps), and the wall clock for what a person or another host reads (message and log
 * stamps). Stream time, the third notion of time, is samples / rate and needs no clock. */
#ifndef GW_BASE_CLOCK_H
#define GW_BASE_CLOCK_H

#include <stdint.h>

/* CLOCK_MONOTONIC in nanoseconds. */
uint64_t gw_now_ns(void);

/* CLOCK_REALTIME in Unix seconds. */
double gw_wall_now(void);

/* "2026-12-14T23:40:00.123Z" (ISO 8601, UTC, milliseconds) for a Unix time. */
void gw_format_wall_time(double unix_s, char out[32]);

/* An ISO 8601 time into ms since the epoch: "2026-12-14T23:40:00.123Z", with a zone
 * ("+01:00", "-0500", "Z"), or without (local time, as ISO 8601 says); a blank for the 'T';
 * seconds and their fraction optional; a date alone is its midnight. 0, or -EINVAL. */
int gw_parse_wall_time(const char *s, int64_t *ms);

#endif
