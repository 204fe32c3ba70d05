#include "eventlog.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

struct gw_eventlog {
	int fd;
	char path[4200];
};

int gw_eventlog_open(const char *directory, struct gw_eventlog **out, char err[GW_ERR_MAX])
{
	struct gw_eventlog *l = calloc(1, sizeof *l);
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
	l->fd = open(l->path, O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0640);
	if (l->fd < 0) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "cannot open the event log %.400s: %s", l->path,
			 strerror(errno));
		free(l);
		return r;
	}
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

int gw_eventlog_append(struct gw_eventlog *l, const json_t *event)
{
	char *line = json_dumps(event, JSON_COMPACT | JSON_REAL_PRECISION(10));
	size_t len, done = 0;
	int r = 0;

	if (!line)
		return -ENOMEM;
	len = strlen(line);
	line[len] = '\n'; /* json_dumps' terminator becomes the line end */
	while (done < len + 1) {
		ssize_t n = write(l->fd, line + done, len + 1 - done);

		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0) {
			r = -errno;
			break;
		}
		done += (size_t)n;
	}
	free(line);
	if (r == 0 && fsync(l->fd) < 0)
		r = -errno;
	return r;
}

const char *gw_eventlog_path(const struct gw_eventlog *l)
{
	return l->path;
}
