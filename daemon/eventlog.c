#include "eventlog.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define TAIL_BYTES (1u << 20)   /* what gw_eventlog_last_alarm reads back */
#define CHUNK 4096

struct gw_eventlog {
	int fd;
	char path[4200];
	uint64_t repaired, lost, lost_pending;
	int last_error;
};

/* Cut a last line without its newline (a write cut short by a crash) back to the previous
 * newline. Returns the bytes cut or negative errno. */
static int64_t repair_tail(int fd)
{
	struct stat st;
	char buf[CHUNK];
	off_t end, keep = 0;

	if (fstat(fd, &st) < 0)
		return -errno;
	end = st.st_size;
	if (end == 0)
		return 0;
	if (pread(fd, buf, 1, end - 1) != 1)
		return -EIO;
	if (buf[0] == '\n')
		return 0;
	for (off_t pos = end; pos > 0 && !keep;) {
		const off_t from = pos > CHUNK ? pos - CHUNK : 0;
		const ssize_t n = pread(fd, buf, (size_t)(pos - from), from);

		if (n != pos - from)
			return -EIO;
		for (ssize_t i = n - 1; i >= 0; i--)
			if (buf[i] == '\n') {
				keep = from + i + 1;
				break;
			}
		pos = from;
	}
	if (ftruncate(fd, keep) < 0 || fsync(fd) < 0)
		return -errno;
	return (int64_t)(end - keep);
}

int gw_eventlog_open(const char *directory, struct gw_eventlog **out, char err[GW_ERR_MAX])
{
	struct gw_eventlog *l = calloc(1, sizeof *l);
	int64_t cut;
	int r;

	if (!l)
		return -ENOMEM;
	if (mkdir(directory, 0750) < 0 && errno != EEXIST) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "[state] directory: cannot create %.400s: %s", directory,
			 strerror(errno));
		free(l);
		return r;
	}
	snprintf(l->path, sizeof l->path, "%s/events.jsonl", directory);
	/* O_RDWR: the tail is read back (repair, last alarm) */
	l->fd = open(l->path, O_RDWR | O_APPEND | O_CREAT | O_CLOEXEC, 0640);
	if (l->fd < 0) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "cannot open the event log %.400s: %s", l->path,
			 strerror(errno));
		free(l);
		return r;
	}
	cut = repair_tail(l->fd);
	if (cut < 0) {
		snprintf(err, GW_ERR_MAX, "the event log %.400s ends in a torn line that cannot be "
			 "cut: %s", l->path, strerror((int)-cut));
		close(l->fd);
		free(l);
		return (int)cut;
	}
	l->repaired = (uint64_t)cut;
	*out = l;
	return 0;
}

void gw_eventlog_close(struct gw_eventlog *l)
{
	if (!l)
		return;
	close(l->fd);
	free(l);
}

static int write_all(int fd, const char *p, size_t len)
{
	size_t done = 0;

	while (done < len) {
		const ssize_t n = write(fd, p + done, len - done);

		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0)
			return -errno;
		if (n == 0)
			return -EIO;
		done += (size_t)n;
	}
	return 0;
}

static int append(struct gw_eventlog *l, const json_t *event, bool count)
{
	char *line = json_dumps(event, JSON_COMPACT | JSON_REAL_PRECISION(10));
	struct stat st = { .st_size = -1 };
	size_t len;
	int r;

	if (!line) {
		r = -ENOMEM;
		goto out;
	}
	len = strlen(line);
	line[len] = '\n'; /* json_dumps' terminator becomes the line end */
	/* where the line starts: a failure part way truncates back to it (we are the only
	 * writer: the daemon holds the state directory) */
	r = fstat(l->fd, &st) < 0 ? -errno : 0;
	if (r == 0)
		r = write_all(l->fd, line, len + 1);
	if (r == 0 && fsync(l->fd) < 0)
		r = -errno;
	if (r < 0 && st.st_size >= 0 && ftruncate(l->fd, st.st_size) < 0) {
		/* nothing more to do: the next open repairs the tail */
	}
out:
	free(line);
	l->last_error = -r;
	if (r < 0 && count) {
		l->lost++;
		l->lost_pending++;
	}
	return r;
}

int gw_eventlog_append(struct gw_eventlog *l, const json_t *event)
{
	return append(l, event, true);
}

int gw_eventlog_try_append(struct gw_eventlog *l, const json_t *event)
{
	return append(l, event, false);
}

const char *gw_eventlog_path(const struct gw_eventlog *l)
{
	return l->path;
}

uint64_t gw_eventlog_repaired(const struct gw_eventlog *l)
{
	return l->repaired;
}

uint64_t gw_eventlog_lost(const struct gw_eventlog *l)
{
	return l->lost;
}

uint64_t gw_eventlog_lost_pending(const struct gw_eventlog *l)
{
	return l->lost_pending;
}

int gw_eventlog_last_error(const struct gw_eventlog *l)
{
	return l->last_error;
}

void gw_eventlog_clear_pending(struct gw_eventlog *l)
{
	l->lost_pending = 0;
}

json_t *gw_eventlog_last_alarm(const struct gw_eventlog *l)
{
	struct stat st;
	char *buf = NULL, *end;
	size_t n;
	off_t from;
	json_t *found = NULL;

	if (fstat(l->fd, &st) < 0 || st.st_size == 0)
		return NULL;
	from = st.st_size > (off_t)TAIL_BYTES ? st.st_size - (off_t)TAIL_BYTES : 0;
	n = (size_t)(st.st_size - from);
	buf = malloc(n + 1);
	if (!buf || pread(l->fd, buf, n, from) != (ssize_t)n)
		goto out;
	buf[n] = 0;
	/* from the end, line by line; a first partial line (from > 0) does not parse */
	end = buf + n;
	while (end > buf && !found) {
		char *start = end - 1;

		*start = 0; /* the newline ending this line */
		while (start > buf && start[-1] != '\n')
			start--;
		if (strstr(start, "\"event\":\"alarm\"")) {
			json_t *o = json_loads(start, 0, NULL);
			const char *ev = json_string_value(json_object_get(o, "event"));

			if (ev && strcmp(ev, "alarm") == 0)
				found = o;
			else
				json_decref(o);
		}
		end = start;
	}
out:
	free(buf);
	return found;
}
