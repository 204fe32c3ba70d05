/* gearwatchd's log: to the journal when stderr is connected to it (JOURNAL_STREAM names
 * stderr's device and inode), otherwise to stderr as "<N>gearwatchd: message" with the
 * syslog priority N, which journald and `systemd-cat` also understand. Thread-safe. */
#ifndef GW_LOG_H
#define GW_LOG_H

#include <syslog.h>

void gw_log_init(void);
void gw_log(int priority, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#endif
