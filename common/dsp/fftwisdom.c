#define _GNU_SOURCE /* mkostemp */
#include "dsp/fftwisdom.h"

#include <errno.h>
#include <fcntl.h>
#include <fftw3.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Our wisdom is a few kB (an entry per codelet and size); anything this large is not ours. */
#define MAX_BYTES (4u << 20)

struct planner {
	const char *file;
	char *(*export_string)(void);
	int (*import_string)(const char *s);
	void (*forget)(void);
};

static const struct planner planners[GW_FFTWISDOM_N] = {
	[GW_FFTWISDOM_DOUBLE] = { GW_FFTWISDOM_FILE_DOUBLE, fftw_export_wisdom_to_string,
				  fftw_import_wisdom_from_string, fftw_forget_wisdom },
	[GW_FFTWISDOM_SINGLE] = { GW_FFTWISDOM_FILE_SINGLE, fftwf_export_wisdom_to_string,
				  fftwf_import_wisdom_from_string, fftwf_forget_wisdom },
};

struct gw_fftwisdom {
	char dir[4096];
	char path[GW_FFTWISDOM_N][4200];
	/* the planner's wisdom as the file holds it (after the import or the last export):
	 * an export that equals it has nothing new to write */
	char *seen[GW_FFTWISDOM_N];
};

int gw_fftwisdom_new(const char *dir, struct gw_fftwisdom **out)
{
	struct gw_fftwisdom *w;

	if (!dir || !dir[0] || strlen(dir) >= sizeof w->dir)
		return -EINVAL;
	w = calloc(1, sizeof *w);
	if (!w)
		return -ENOMEM;
	snprintf(w->dir, sizeof w->dir, "%s", dir);
	for (int p = 0; p < GW_FFTWISDOM_N; p++)
		snprintf(w->path[p], sizeof w->path[p], "%s/%s", dir, planners[p].file);
	*out = w;
	return 0;
}

void gw_fftwisdom_free(struct gw_fftwisdom *w)
{
	if (!w)
		return;
	for (int p = 0; p < GW_FFTWISDOM_N; p++)
		free(w->seen[p]);
	free(w);
}

const char *gw_fftwisdom_dir(const struct gw_fftwisdom *w)
{
	return w->dir;
}

const char *gw_fftwisdom_path(const struct gw_fftwisdom *w, enum gw_fftwisdom_prec p)
{
	return w->path[p];
}

/* Entries of an exported wisdom: one line each, indented, after the header line. */
static int entries(const char *s)
{
	int n = 0;

	for (const char *l = strchr(s, '\n'); l; l = strchr(l + 1, '\n'))
		if (l[1] == ' ')
			n++;
	return n;
}

/* The header's length up to its end of line, and up to the solver signature ("(fftw-3.3.10
 * fftw_wisdom" before " #x458a31c8 #x... #x... #x..."). */
static size_t line_len(const char *s)
{
	return strcspn(s, "\n");
}

static size_t name_len(const char *s)
{
	const char *sig = strstr(s, " #x");
	const size_t l = line_len(s);

	return sig && (size_t)(sig - s) < l ? (size_t)(sig - s) : l;
}

/* errno, never 0: a failure is never taken for a success */
static int errno_or_eio(void)
{
	return errno ? errno : EIO;
}

static int read_whole(const char *path, char **out, char msg[GW_ERR_MAX])
{
	struct stat st;
	char *buf = NULL;
	size_t got = 0;
	int fd, e = 0;

	fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
	if (fd < 0) {
		e = errno_or_eio();
		if (e != ENOENT)
			gw_errf(msg, "%s: cannot read the FFTW wisdom: %s", path, strerror(e));
		return -e;
	}
	if (fstat(fd, &st) < 0) {
		e = errno_or_eio();
		gw_errf(msg, "%s: cannot read the FFTW wisdom: %s", path, strerror(e));
		goto out;
	}
	if (!S_ISREG(st.st_mode)) {
		e = EINVAL;
		gw_errf(msg, "%s: not a regular file, not FFTW wisdom", path);
		goto out;
	}
	if ((uint64_t)st.st_size > MAX_BYTES) {
		e = EFBIG;
		gw_errf(msg, "%s: %lld bytes, over the %u MiB that FFTW wisdom of ours can take",
			path, (long long)st.st_size, MAX_BYTES >> 20);
		goto out;
	}
	buf = malloc((size_t)st.st_size + 1);
	if (!buf) {
		e = ENOMEM;
		gw_errf(msg, "%s: cannot read the FFTW wisdom: %s", path, strerror(e));
		goto out;
	}
	while (got < (size_t)st.st_size) {
		const ssize_t n = read(fd, buf + got, (size_t)st.st_size - got);

		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0) {
			e = n < 0 ? errno_or_eio() : EIO;
			gw_errf(msg, "%s: cannot read the FFTW wisdom: %s", path,
				n < 0 ? strerror(e) : "the file shrank while being read");
			goto out;
		}
		got += (size_t)n;
	}
	buf[got] = '\0';
	if (strlen(buf) != got) {
		e = EINVAL;
		gw_errf(msg, "%s: corrupt FFTW wisdom (a NUL byte at offset %zu)", path,
			strlen(buf));
	}
out:
	close(fd);
	if (e) {
		free(buf);
		return -e;
	}
	*out = buf;
	return 0;
}

/* The lines of an exported wisdom sorted: FFTW exports its hash table in an order that
 * depends on how the entries went in, so the same wisdom may come out in another order. */
static int cmp_line(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

static char *canonical(const char *s)
{
	size_t n = 1, len = strlen(s), k = 0;
	char *copy = malloc(len + 1), *out = malloc(len + 2), **line;

	for (const char *c = s; *c; c++)
		n += *c == '\n';
	line = malloc(n * sizeof *line);
	if (!copy || !out || !line) {
		free(copy);
		free(out);
		free(line);
		return NULL;
	}
	memcpy(copy, s, len + 1);
	for (char *l = copy, *e; l && *l; l = e ? e + 1 : NULL) {
		e = strchr(l, '\n');
		if (e)
			*e = '\0';
		line[k++] = l;
	}
	qsort(line, k, sizeof *line, cmp_line);
	out[0] = '\0';
	for (size_t i = 0, at = 0; i < k; i++) {
		const size_t l = strlen(line[i]);

		memcpy(out + at, line[i], l);
		out[at + l] = '\n';
		out[at += l + 1] = '\0';
	}
	free(line);
	free(copy);
	return out;
}

/* Why file, which this planner refused, is not its wisdom: the header names the library
 * ("fftw-3.3.10 fftw_wisdom") and the signature of its solvers (the codelets built in). */
static void refusal(const struct planner *pl, const char *path, const char *file,
		    char msg[GW_ERR_MAX])
{
	char *mine = pl->export_string();
	const char *m = mine ? mine : "(fftw";
	const size_t fn = name_len(file), mn = name_len(m);
	const size_t fl = line_len(file), ml = line_len(m);

	if (file[0] != '(' || fn < 2 || !strchr(file, '\n'))
		gw_errf(msg, "%s: corrupt FFTW wisdom (no \"%.*s\" header line)", path,
			(int)(mn - 1), m + 1);
	else if (fn != mn || memcmp(file, m, fn) != 0)
		gw_errf(msg, "%s: FFTW wisdom of \"%.*s\", not of this \"%.*s\" (another FFTW "
			"version or precision)", path, (int)(fn - 1 > 100 ? 100 : fn - 1), file + 1,
			(int)(mn - 1), m + 1);
	else if (fl != ml || memcmp(file, m, fl) != 0)
		gw_errf(msg, "%s: FFTW wisdom of another build of %.*s (solver signature%.*s, "
			"this one's%.*s)", path, (int)(mn - 1), m + 1,
			(int)(fl - fn > 60 ? 60 : fl - fn), file + fn, (int)(ml - mn), m + mn);
	else
		gw_errf(msg, "%s: corrupt FFTW wisdom (FFTW cannot parse it)", path);
	free(mine);
}

int gw_fftwisdom_import(struct gw_fftwisdom *w, enum gw_fftwisdom_prec p, char msg[GW_ERR_MAX])
{
	const struct planner *pl = &planners[p];
	const char *path = w->path[p];
	char *file = NULL;
	int r;

	msg[0] = '\0';
	free(w->seen[p]);
	w->seen[p] = NULL;
	r = read_whole(path, &file, msg);
	if (r == -ENOENT)
		return 0;
	if (r < 0)
		return r;
	if (!file)
		return -EIO;
	if (!pl->import_string(file)) {
		refusal(pl, path, file, msg);
		/* what a failed import may have taken in part is not trusted */
		pl->forget();
		free(file);
		return -EINVAL;
	}
	w->seen[p] = canonical(file);
	r = entries(file);
	free(file);
	return r;
}

int gw_fftwisdom_export(struct gw_fftwisdom *w, enum gw_fftwisdom_prec p, char msg[GW_ERR_MAX])
{
	const struct planner *pl = &planners[p];
	const char *path = w->path[p];
	char tmp[sizeof w->path[p] + 16];
	char *s = pl->export_string(), *c;
	size_t len, done = 0;
	int fd = -1, e = 0, n;

	msg[0] = '\0';
	if (!s) {
		gw_errf(msg, "%s: cannot export the FFTW wisdom: %s", path, strerror(ENOMEM));
		return -ENOMEM;
	}
	n = entries(s);
	c = canonical(s);
	if (n == 0 || (c && w->seen[p] && strcmp(c, w->seen[p]) == 0)) {
		free(c);
		free(s);
		return 0;
	}
	len = strlen(s);
	/* beside the file, so that the rename replaces it in one step; the random name keeps a
	 * second process writing the same directory off this one's temporary file */
	snprintf(tmp, sizeof tmp, "%s/.%s.XXXXXX", w->dir, pl->file);
	fd = mkostemp(tmp, O_CLOEXEC);
	if (fd < 0) {
		e = errno_or_eio();
		goto out;
	}
	while (done < len) {
		const ssize_t k = write(fd, s + done, len - done);

		if (k < 0 && errno == EINTR)
			continue;
		if (k < 0) {
			e = errno_or_eio();
			break;
		}
		done += (size_t)k;
	}
	if (!e && (fchmod(fd, 0640) < 0 || fsync(fd) < 0))
		e = errno_or_eio();
	if (close(fd) < 0 && !e)
		e = errno_or_eio();
	if (!e && rename(tmp, path) < 0)
		e = errno_or_eio();
	if (e)
		unlink(tmp);
out:
	if (e) {
		gw_errf(msg, "%s: cannot write the FFTW wisdom: %s", path, strerror(e));
		free(c);
		free(s);
		return -e;
	}
	free(s);
	free(w->seen[p]);
	w->seen[p] = c;
	return n;
}
