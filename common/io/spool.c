#include "spool.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <limits.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define MAGIC 0x31535747u
#define HDR 24u

/* What is known of one record without reading it: enough to find, count and drop it. */
struct entry {
	uint64_t id;
	uint32_t off;
	uint32_t len;
	uint8_t cls;
};

struct segment {
	char path[PATH_MAX + 32];
	int fd;
	uint64_t bytes;
	struct entry *e;
	size_t n, cap;
	bool dirty;           /* written since the last fdatasync */
};

struct reader {
	char name[GW_SPOOL_READER_NAME_MAX];
	uint64_t cursor;      /* delivered up to here */
	uint64_t cursor_disk; /* as in the cursor file */
	uint64_t read;        /* read up to here (>= cursor, or back to it by a rewind) */
};

struct gw_spool {
	pthread_mutex_t lock;
	char dir[PATH_MAX - 64];    /* room for the file names */
	uint64_t max_bytes, seg_bytes, total_bytes, next_id;
	struct segment *seg;  /* oldest first; the last one is appended to */
	size_t n_seg, cap_seg;
	struct reader r[GW_SPOOL_READERS];
	size_t n_r;
	uint64_t dropped[GW_SPOOL_CLASSES], corrupt_bytes;
};

static uint32_t crc_table[256];

static void crc_init(void)
{
	for (uint32_t i = 0; i < 256; i++) {
		uint32_t c = i;

		for (int k = 0; k < 8; k++)
			c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
		crc_table[i] = c;
	}
}

uint32_t gw_spool_crc32(uint32_t crc, const void *data, size_t len)
{
	static pthread_once_t once = PTHREAD_ONCE_INIT;
	const uint8_t *p = data;

	pthread_once(&once, crc_init);
	crc = ~crc;
	while (len--)
		crc = crc_table[(crc ^ *p++) & 0xFF] ^ (crc >> 8);
	return ~crc;
}

static void put32(uint8_t *p, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static void put64(uint8_t *p, uint64_t v)
{
	for (int i = 0; i < 8; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static uint32_t get32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get64(const uint8_t *p)
{
	return (uint64_t)get32(p) | (uint64_t)get32(p + 4) << 32;
}

/* "PATH: WHAT: strerror" (or "PATH: strerror" for an empty what), -e. */
static int fail(char err[GW_ERR_MAX], int e, const char *what, const char *path)
{
	snprintf(err, GW_ERR_MAX, "%.300s: %s%s%s", path, what, *what ? ": " : "", strerror(e));
	return -e;
}

static int push_entry(struct segment *s, const struct entry *en)
{
	if (s->n == s->cap) {
		size_t cap = s->cap ? 2 * s->cap : 256;
		struct entry *e = realloc(s->e, cap * sizeof *e);

		if (!e)
			return -ENOMEM;
		s->e = e;
		s->cap = cap;
	}
	s->e[s->n++] = *en;
	return 0;
}

/* Read the records of an opened segment into its index; truncate at the first bad one. */
static int scan_segment(struct gw_spool *sp, struct segment *s, char err[GW_ERR_MAX])
{
	struct stat st;
	uint64_t off = 0;
	uint8_t h[HDR];
	uint8_t *buf = NULL;
	size_t bufsize = 0;
	int rc = 0;

	if (fstat(s->fd, &st) < 0)
		return fail(err, errno, "", s->path);
	while (off + HDR <= (uint64_t)st.st_size) {
		if (pread(s->fd, h, HDR, (off_t)off) != (ssize_t)HDR)
			break;
		const uint32_t len = get32(h + 4);

		if (get32(h) != MAGIC || len > GW_SPOOL_RECORD_MAX || h[16] >= GW_SPOOL_CLASSES ||
		    off + HDR + len > (uint64_t)st.st_size)
			break;
		if (len > bufsize) {
			uint8_t *nb = realloc(buf, len);

			if (!nb) {
				rc = -ENOMEM;
				goto out;
			}
			buf = nb;
			bufsize = len;
		}
		if (pread(s->fd, buf, len, (off_t)(off + HDR)) != (ssize_t)len)
			break;
		uint32_t crc = gw_spool_crc32(0, h + 8, 12);

		crc = gw_spool_crc32(crc, buf, len);
		if (crc != get32(h + 20))
			break;

		const struct entry en = { .id = get64(h + 8), .off = (uint32_t)off, .len = len,
					  .cls = h[16] };

		/* ids only grow: one out of order is damage, not a record */
		if (s->n && en.id <= s->e[s->n - 1].id)
			break;
		if (push_entry(s, &en) < 0) {
			rc = -ENOMEM;
			goto out;
		}
		off += HDR + len;
	}
	if (off < (uint64_t)st.st_size) {
		sp->corrupt_bytes += (uint64_t)st.st_size - off;
		if (ftruncate(s->fd, (off_t)off) < 0) {
			rc = fail(err, errno, "cannot truncate a damaged tail", s->path);
			goto out;
		}
	}
	s->bytes = off;
out:
	free(buf);
	if (rc == -ENOMEM)
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", s->path);
	return rc;
}

static struct segment *add_segment(struct gw_spool *sp)
{
	if (sp->n_seg == sp->cap_seg) {
		size_t cap = sp->cap_seg ? 2 * sp->cap_seg : 16;
		struct segment *n = realloc(sp->seg, cap * sizeof *n);

		if (!n)
			return NULL;
		sp->seg = n;
		sp->cap_seg = cap;
	}
	struct segment *s = &sp->seg[sp->n_seg++];

	memset(s, 0, sizeof *s);
	s->fd = -1;
	return s;
}

static void drop_segment_at(struct gw_spool *sp, size_t i)
{
	struct segment *s = &sp->seg[i];

	if (s->fd >= 0)
		close(s->fd);
	unlink(s->path);
	sp->total_bytes -= s->bytes;
	free(s->e);
	memmove(&sp->seg[i], &sp->seg[i + 1], (sp->n_seg - i - 1) * sizeof *s);
	sp->n_seg--;
}

/* A new segment to append to, its first record to be next_id. */
static int new_segment(struct gw_spool *sp, char err[GW_ERR_MAX])
{
	struct segment *s = add_segment(sp);

	if (!s) {
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", sp->dir);
		return -ENOMEM;
	}
	snprintf(s->path, sizeof s->path, "%s/spool-%016" PRIx64 ".seg", sp->dir, sp->next_id);
	s->fd = open(s->path, O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0640);
	if (s->fd < 0) {
		const int e = errno;

		sp->n_seg--;
		return fail(err, e, "cannot create", s->path);
	}
	return 0;
}

static int read_cursor(const char *path, uint64_t *out, char err[GW_ERR_MAX])
{
	FILE *f = fopen(path, "re");
	char line[64];
	char *end;

	*out = 0;
	if (!f)
		return errno == ENOENT ? 0 : fail(err, errno, "", path);
	if (!fgets(line, sizeof line, f)) {
		fclose(f);
		return 0;   /* an empty file: written by nobody yet */
	}
	fclose(f);
	errno = 0;
	*out = strtoull(line, &end, 10);
	if (errno || end == line || (*end && *end != '\n')) {
		snprintf(err, GW_ERR_MAX, "%.300s:1: expected the id of a record, got '%.20s'", path,
			 line);
		return -EINVAL;
	}
	return 0;
}

static int cmp_names(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

static bool valid_name(const char *s)
{
	if (!*s || strlen(s) >= GW_SPOOL_READER_NAME_MAX)
		return false;
	for (; *s; s++)
		if (!isalnum((unsigned char)*s) && *s != '_' && *s != '-')
			return false;
	return true;
}

/* The segment files of dir, sorted (by first id: the names have fixed width). */
static int list_segments(struct gw_spool *sp, char err[GW_ERR_MAX])
{
	DIR *d = opendir(sp->dir);
	struct dirent *de;
	char **names = NULL;
	size_t n = 0, cap = 0;
	int rc = 0;

	if (!d)
		return fail(err, errno, "", sp->dir);
	while ((de = readdir(d))) {
		const size_t len = strlen(de->d_name);

		if (len != 6 + 16 + 4 || strncmp(de->d_name, "spool-", 6) != 0 ||
		    strcmp(de->d_name + len - 4, ".seg") != 0)
			continue;
		if (n == cap) {
			char **nn = realloc(names, (cap = cap ? 2 * cap : 16) * sizeof *nn);

			if (!nn) {
				rc = -ENOMEM;
				goto out;
			}
			names = nn;
		}
		if (!(names[n] = strdup(de->d_name))) {
			rc = -ENOMEM;
			goto out;
		}
		n++;
	}
	if (n)
		qsort(names, n, sizeof *names, cmp_names);
	for (size_t i = 0; i < n && rc == 0; i++) {
		struct segment *s = add_segment(sp);

		if (!s) {
			rc = -ENOMEM;
			break;
		}
		snprintf(s->path, sizeof s->path, "%s/%s", sp->dir, names[i]);
		s->fd = open(s->path, O_RDWR | O_APPEND | O_CLOEXEC);
		if (s->fd < 0) {
			rc = fail(err, errno, "", s->path);
			sp->n_seg--;
			break;
		}
		rc = scan_segment(sp, s, err);
		if (rc == 0 && s->n && sp->n_seg > 1) {
			const struct segment *prev = &sp->seg[sp->n_seg - 2];

			if (prev->n && s->e[0].id <= prev->e[prev->n - 1].id) {
				snprintf(err, GW_ERR_MAX, "%.200s: its first record (id %" PRIu64
					 ") is not after the last of %.200s (id %" PRIu64 ")", s->path,
					 s->e[0].id, prev->path, prev->e[prev->n - 1].id);
				rc = -EINVAL;
			}
		}
		if (rc == 0)
			sp->total_bytes += s->bytes;
	}
out:
	if (rc == -ENOMEM)
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", sp->dir);
	for (size_t i = 0; i < n; i++)
		free(names[i]);
	free(names);
	closedir(d);
	return rc;
}

int gw_spool_open(const char *dir, uint64_t max_bytes, const char *const *readers,
		  size_t n_readers, struct gw_spool **out, char err[GW_ERR_MAX])
{
	struct gw_spool *sp;
	int rc;

	*out = NULL;
	if (n_readers < 1 || n_readers > GW_SPOOL_READERS || max_bytes < (256u << 10)) {
		snprintf(err, GW_ERR_MAX, "%.300s: 1 to %d readers and at least 256 KiB expected", dir,
			 GW_SPOOL_READERS);
		return -EINVAL;
	}
	if (strlen(dir) >= sizeof sp->dir) {
		snprintf(err, GW_ERR_MAX, "%.300s: path too long", dir);
		return -ENAMETOOLONG;
	}
	if (mkdir(dir, 0750) < 0 && errno != EEXIST)
		return fail(err, errno, "cannot create the spool directory", dir);
	sp = calloc(1, sizeof *sp);
	if (!sp) {
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", dir);
		return -ENOMEM;
	}
	pthread_mutex_init(&sp->lock, NULL);
	snprintf(sp->dir, sizeof sp->dir, "%s", dir);
	sp->max_bytes = max_bytes;
	sp->seg_bytes = max_bytes / 16;
	if (sp->seg_bytes < (64u << 10))
		sp->seg_bytes = 64u << 10;
	if (sp->seg_bytes > (16u << 20))
		sp->seg_bytes = 16u << 20;
	sp->next_id = 1;
	for (size_t i = 0; i < n_readers; i++) {
		char path[PATH_MAX];

		if (!valid_name(readers[i])) {
			snprintf(err, GW_ERR_MAX, "%.300s: reader name '%s': letters, digits, '_' or '-'",
				 dir, readers[i]);
			rc = -EINVAL;
			goto fail;
		}
		snprintf(sp->r[i].name, sizeof sp->r[i].name, "%s", readers[i]);
		snprintf(path, sizeof path, "%s/cursor-%s", dir, readers[i]);
		rc = read_cursor(path, &sp->r[i].cursor, err);
		if (rc < 0)
			goto fail;
		sp->r[i].cursor_disk = sp->r[i].read = sp->r[i].cursor;
		if (sp->r[i].cursor >= sp->next_id)
			sp->next_id = sp->r[i].cursor + 1;
	}
	sp->n_r = n_readers;
	rc = list_segments(sp, err);
	if (rc < 0)
		goto fail;
	/* empty segments (a rotation just before a crash) hold nothing: drop them but the last */
	for (size_t i = 0; i + 1 < sp->n_seg;)
		if (sp->seg[i].n == 0)
			drop_segment_at(sp, i);
		else
			i++;
	for (size_t i = sp->n_seg; i-- > 0;)
		if (sp->seg[i].n) {
			const uint64_t last = sp->seg[i].e[sp->seg[i].n - 1].id;

			if (last >= sp->next_id)
				sp->next_id = last + 1;
			break;
		}
	if (sp->n_seg == 0 || sp->seg[sp->n_seg - 1].bytes >= sp->seg_bytes) {
		rc = new_segment(sp, err);
		if (rc < 0)
			goto fail;
	}
	*out = sp;
	return 0;
fail:
	gw_spool_close(sp);
	return rc;
}

void gw_spool_close(struct gw_spool *sp)
{
	if (!sp)
		return;
	for (size_t i = 0; i < sp->n_seg; i++) {
		if (sp->seg[i].fd >= 0)
			close(sp->seg[i].fd);
		free(sp->seg[i].e);
	}
	free(sp->seg);
	pthread_mutex_destroy(&sp->lock);
	free(sp);
}

/* The lowest id every reader still needs (records at or below were delivered by all). */
static uint64_t min_cursor(const struct gw_spool *sp)
{
	uint64_t m = UINT64_MAX;

	for (size_t i = 0; i < sp->n_r; i++)
		if (sp->r[i].cursor < m)
			m = sp->r[i].cursor;
	return m;
}

/* Rewrite segment i without its records of class cls (the oldest of that class go first
 * because i is the oldest segment holding any). Records no reader still needed are not
 * counted as dropped. */
static int compact(struct gw_spool *sp, size_t i, unsigned cls, char err[GW_ERR_MAX])
{
	struct segment *s = &sp->seg[i];
	char tmp[sizeof s->path + 8];
	uint8_t *buf = NULL;
	size_t bufsize = 0, kept = 0;
	uint64_t off = 0;
	const uint64_t done = min_cursor(sp);
	int fd, rc = 0;

	snprintf(tmp, sizeof tmp, "%s.tmp", s->path);
	fd = open(tmp, O_RDWR | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0640);
	if (fd < 0)
		return fail(err, errno, "cannot create", tmp);
	for (size_t k = 0; k < s->n; k++) {
		struct entry en = s->e[k];
		const size_t n = HDR + en.len;

		if (en.cls == cls) {
			if (en.id > done)
				sp->dropped[cls]++;
			continue;
		}
		if (n > bufsize) {
			uint8_t *nb = realloc(buf, n);

			if (!nb) {
				rc = -ENOMEM;
				snprintf(err, GW_ERR_MAX, "%.300s: out of memory", s->path);
				goto out;
			}
			buf = nb;
			bufsize = n;
		}
		if (pread(s->fd, buf, n, en.off) != (ssize_t)n || write(fd, buf, n) != (ssize_t)n) {
			rc = fail(err, errno ? errno : EIO, "cannot compact", s->path);
			goto out;
		}
		en.off = (uint32_t)off;
		off += n;
		s->e[kept++] = en;
	}
	if (fdatasync(fd) < 0 || rename(tmp, s->path) < 0) {
		rc = fail(err, errno, "cannot replace", s->path);
		goto out;
	}
	close(s->fd);
	s->fd = fd;
	fd = -1;
	sp->total_bytes -= s->bytes - off;
	s->bytes = off;
	s->n = kept;
out:
	if (fd >= 0) {
		close(fd);
		unlink(tmp);
	}
	free(buf);
	return rc;
}

/* Make room for need more bytes: drop by class, lowest first, oldest first. */
static int make_room(struct gw_spool *sp, uint64_t need, char err[GW_ERR_MAX])
{
	while (sp->total_bytes + need > sp->max_bytes) {
		size_t at = SIZE_MAX;
		unsigned cls = GW_SPOOL_CLASSES;

		for (unsigned c = 0; c < GW_SPOOL_CLASSES && at == SIZE_MAX; c++)
			for (size_t i = 0; i < sp->n_seg && at == SIZE_MAX; i++)
				for (size_t k = 0; k < sp->seg[i].n; k++)
					if (sp->seg[i].e[k].cls == c) {
						at = i;
						cls = c;
						break;
					}
		if (at == SIZE_MAX)
			return 0;   /* nothing left to drop: one record larger than the bound */
		/* never rewrite the segment being appended to: start another first */
		if (at == sp->n_seg - 1) {
			const int rc = new_segment(sp, err);

			if (rc < 0)
				return rc;
		}
		const int rc = compact(sp, at, cls, err);

		if (rc < 0)
			return rc;
		if (sp->seg[at].n == 0)
			drop_segment_at(sp, at);
	}
	return 0;
}

int gw_spool_append(struct gw_spool *sp, unsigned cls, const void *data, size_t len,
		    uint64_t *id, char err[GW_ERR_MAX])
{
	uint8_t h[HDR] = { 0 };
	int rc;

	if (len > GW_SPOOL_RECORD_MAX || cls >= GW_SPOOL_CLASSES) {
		snprintf(err, GW_ERR_MAX, "%.300s: a record of %zu bytes, class %u (at most %u bytes, "
			 "class < %d)", sp->dir, len, cls, GW_SPOOL_RECORD_MAX, GW_SPOOL_CLASSES);
		return -EMSGSIZE;
	}
	pthread_mutex_lock(&sp->lock);
	struct segment *s = &sp->seg[sp->n_seg - 1];

	if (s->bytes + HDR + len > sp->seg_bytes && s->n) {
		rc = new_segment(sp, err);
		if (rc < 0)
			goto out;
	}
	rc = make_room(sp, HDR + len, err);
	if (rc < 0)
		goto out;
	s = &sp->seg[sp->n_seg - 1];
	put32(h, MAGIC);
	put32(h + 4, (uint32_t)len);
	put64(h + 8, sp->next_id);
	h[16] = (uint8_t)cls;
	put32(h + 20, gw_spool_crc32(gw_spool_crc32(0, h + 8, 12), data, len));

	uint8_t stackbuf[8192];
	uint8_t *one = HDR + len <= sizeof stackbuf ? stackbuf : malloc(HDR + len);

	if (!one) {
		rc = -ENOMEM;
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", sp->dir);
		goto out;
	}
	/* one write(2): a killed process leaves a whole record or a torn tail, never a header
	 * whose payload is missing in the middle of the file */
	memcpy(one, h, HDR);
	memcpy(one + HDR, data, len);
	const ssize_t w = write(s->fd, one, HDR + len);
	const int we = errno;

	if (one != stackbuf)
		free(one);
	if (w != (ssize_t)(HDR + len)) {
		/* a short write leaves bytes the scan at the next open will cut */
		if (w > 0 && ftruncate(s->fd, (off_t)s->bytes) < 0) {
			/* the next open truncates it */
		}
		rc = fail(err, w < 0 ? we : ENOSPC, "cannot write", s->path);
		goto out;
	}
	const struct entry en = { .id = sp->next_id, .off = (uint32_t)s->bytes, .len = (uint32_t)len,
				  .cls = (uint8_t)cls };

	rc = push_entry(s, &en);
	if (rc < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", sp->dir);
		goto out;
	}
	s->bytes += HDR + len;
	s->dirty = true;
	sp->total_bytes += HDR + len;
	if (id)
		*id = sp->next_id;
	sp->next_id++;
out:
	pthread_mutex_unlock(&sp->lock);
	return rc;
}

/* The first record with an id above after: segment and index; false when there is none. */
static bool find_after(const struct gw_spool *sp, uint64_t after, size_t *si, size_t *ki)
{
	for (size_t i = 0; i < sp->n_seg; i++) {
		const struct segment *s = &sp->seg[i];
		size_t lo = 0, hi = s->n;

		if (!s->n || s->e[s->n - 1].id <= after)
			continue;
		while (lo < hi) {
			const size_t mid = lo + (hi - lo) / 2;

			if (s->e[mid].id <= after)
				lo = mid + 1;
			else
				hi = mid;
		}
		*si = i;
		*ki = lo;
		return true;
	}
	return false;
}

int gw_spool_next(struct gw_spool *sp, size_t reader, struct gw_spool_rec *rec, void *buf,
		  size_t size, char err[GW_ERR_MAX])
{
	size_t si, ki;
	int rc = 0;

	pthread_mutex_lock(&sp->lock);
	struct reader *r = &sp->r[reader];

	if (!find_after(sp, r->read, &si, &ki))
		goto out;

	const struct segment *s = &sp->seg[si];
	const struct entry *en = &s->e[ki];

	rec->id = en->id;
	rec->cls = en->cls;
	rec->len = en->len;
	if (en->len > size) {
		rc = -ENOBUFS;
		snprintf(err, GW_ERR_MAX, "%.300s: record %" PRIu64 " of %u bytes", s->path, en->id,
			 en->len);
		goto out;
	}
	if (pread(s->fd, buf, en->len, (off_t)en->off + HDR) != (ssize_t)en->len) {
		rc = fail(err, errno ? errno : EIO, "cannot read", s->path);
		goto out;
	}
	r->read = en->id;
	rc = 1;
out:
	pthread_mutex_unlock(&sp->lock);
	return rc;
}

void gw_spool_commit(struct gw_spool *sp, size_t reader, uint64_t id)
{
	pthread_mutex_lock(&sp->lock);
	if (id > sp->r[reader].cursor)
		sp->r[reader].cursor = id;
	if (sp->r[reader].read < id)
		sp->r[reader].read = id;
	pthread_mutex_unlock(&sp->lock);
}

void gw_spool_rewind(struct gw_spool *sp, size_t reader)
{
	pthread_mutex_lock(&sp->lock);
	sp->r[reader].read = sp->r[reader].cursor;
	pthread_mutex_unlock(&sp->lock);
}

static int write_cursor(const struct gw_spool *sp, const struct reader *r, char err[GW_ERR_MAX])
{
	char path[PATH_MAX + 40], tmp[PATH_MAX + 48], text[32];
	int fd, n;

	snprintf(path, sizeof path, "%s/cursor-%s", sp->dir, r->name);
	snprintf(tmp, sizeof tmp, "%s.tmp", path);
	n = snprintf(text, sizeof text, "%" PRIu64 "\n", r->cursor);
	fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
	if (fd < 0)
		return fail(err, errno, "cannot create", tmp);
	if (write(fd, text, (size_t)n) != n || fsync(fd) < 0) {
		const int e = errno ? errno : EIO;

		close(fd);
		unlink(tmp);
		return fail(err, e, "cannot write", tmp);
	}
	close(fd);
	if (rename(tmp, path) < 0)
		return fail(err, errno, "cannot replace", path);
	return 0;
}

int gw_spool_flush(struct gw_spool *sp, char err[GW_ERR_MAX])
{
	bool moved = false;
	int rc = 0;

	pthread_mutex_lock(&sp->lock);
	for (size_t i = 0; i < sp->n_seg; i++)
		if (sp->seg[i].dirty) {
			if (fdatasync(sp->seg[i].fd) < 0) {
				rc = fail(err, errno, "fdatasync", sp->seg[i].path);
				goto out;
			}
			sp->seg[i].dirty = false;
		}
	for (size_t i = 0; i < sp->n_r; i++)
		if (sp->r[i].cursor != sp->r[i].cursor_disk) {
			rc = write_cursor(sp, &sp->r[i], err);
			if (rc < 0)
				goto out;
			sp->r[i].cursor_disk = sp->r[i].cursor;
			moved = true;
		}
	if (moved) {
		const int dfd = open(sp->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);

		if (dfd >= 0) {
			fsync(dfd);
			close(dfd);
		}
	}
	/* only now that the cursors are on disk: a segment every reader passed, not the last */
	const uint64_t done = min_cursor(sp);

	while (sp->n_seg > 1 && (sp->seg[0].n == 0 || sp->seg[0].e[sp->seg[0].n - 1].id <= done))
		drop_segment_at(sp, 0);
out:
	pthread_mutex_unlock(&sp->lock);
	return rc;
}

void gw_spool_stats(struct gw_spool *sp, struct gw_spool_stats *st)
{
	memset(st, 0, sizeof *st);
	pthread_mutex_lock(&sp->lock);
	st->bytes = sp->total_bytes;
	st->segments = sp->n_seg;
	for (size_t i = 0; i < sp->n_seg; i++)
		st->records += sp->seg[i].n;
	for (size_t r = 0; r < sp->n_r; r++) {
		size_t si, ki;

		st->cursor[r] = sp->r[r].cursor;
		if (!find_after(sp, sp->r[r].cursor, &si, &ki))
			continue;
		st->pending[r] = sp->seg[si].n - ki;
		for (size_t i = si + 1; i < sp->n_seg; i++)
			st->pending[r] += sp->seg[i].n;
	}
	memcpy(st->dropped, sp->dropped, sizeof st->dropped);
	st->corrupt_bytes = sp->corrupt_bytes;
	st->next_id = sp->next_id;
	pthread_mutex_unlock(&sp->lock);
}
