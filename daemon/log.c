#include "log.h"

#include <errno.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <systemd/sd-journal.h>

/* set by gw_log_init before any other thread starts, then only read: no lock needed */
static bool to_journal;

/* systemd sets JOURNAL_STREAM=DEV:INO for a stderr connected to the journal; a stderr
 * redirected since (by a wrapper) no longer matches it. */
static bool stderr_is(const char *journal_stream)
{
	unsigned long long dev, ino;
	char *end;
	struct stat st;

	errno = 0;
	dev = strtoull(journal_stream, &end, 10);
	if (errno || end == journal_stream || *end != ':')
		return false;
	journal_stream = end + 1;
	ino = strtoull(journal_stream, &end, 10);
	if (errno || end == journal_stream || *end)
		return false;
	return fstat(2, &st) == 0 && (unsigned long long)st.st_dev == dev &&
	       (unsigned long long)st.st_ino == ino;
}

void gw_log_init(void)
{
	const char *js = getenv("JOURNAL_STREAM");

	to_journal = js && stderr_is(js);
}

void gw_log(int priority, const char *fmt, ...)
{
	char msg[2048];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	if (to_journal)
		sd_journal_send("MESSAGE=%s", msg, "PRIORITY=%d", priority,
				"SYSLOG_IDENTIFIER=gearwatchd", NULL);
	else
		fprintf(stderr, "<%d>gearwatchd: %s\n", priority, msg);
}
