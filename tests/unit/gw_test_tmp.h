/* Temporary files for the unit tests: one fresh directory per request under $TMPDIR (or /tmp),
 * removed with everything in it when the test program exits, so that a test that fails half
 * way (cmocka leaves the test function at the first failed assertion, past its own clean-up)
 * leaves nothing behind either.
 *
 *   char dir[PATH_MAX], path[PATH_MAX];
 *   assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "capture"), 0);  // $TMPDIR/gw-capture-XXXXXX
 *   gw_test_path(dir, "x.json", path, sizeof path);                    // dir/x.json
 *
 * A test that checks its own clean-up (a teardown returning rmdir's result) keeps doing so:
 * what it removed is simply no longer there at exit. gw_test_tmpdir_remove() is `rm -rf` of
 * one such directory, for the tests that used to run it through system(). */
#ifndef GW_TEST_TMP_H
#define GW_TEST_TMP_H

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define GW_TEST_TMP_MAX 32

struct gw_test_tmp_registry {
	pid_t owner;
	int n;
	char dirs[GW_TEST_TMP_MAX][PATH_MAX];
};

/* A function-local static rather than a file-scope one: every test includes this header, and
 * an unused static variable is a warning (an error here), an unused static inline function is
 * not. */
static inline struct gw_test_tmp_registry *gw_test_tmp_registry(void)
{
	static struct gw_test_tmp_registry r;

	return &r;
}

/* Removes NAME in the directory open as DIRFD, and all below it; never follows a symbolic
 * link (it is removed, not what it points to). openat/unlinkat rather than nftw(3): nftw needs
 * _XOPEN_SOURCE defined before the first system header, which a shared header cannot ensure. */
/* NOLINTNEXTLINE(misc-no-recursion): as deep as the tree a test made, a few levels */
static inline int gw_test_rm_at(int dirfd, const char *name)
{
	struct stat st;
	DIR *d;
	struct dirent *e;
	int fd, rc = 0;

	if (fstatat(dirfd, name, &st, AT_SYMLINK_NOFOLLOW) < 0)
		return errno == ENOENT ? 0 : -1;
	if (!S_ISDIR(st.st_mode))
		return unlinkat(dirfd, name, 0) < 0 && errno != ENOENT ? -1 : 0;
	fd = openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
	if (fd < 0)
		return -1;
	d = fdopendir(fd);
	if (!d) {
		close(fd);
		return -1;
	}
	while ((e = readdir(d))) {
		if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
			continue;
		if (gw_test_rm_at(fd, e->d_name) < 0)
			rc = -1;
	}
	closedir(d);
	if (unlinkat(dirfd, name, AT_REMOVEDIR) < 0 && errno != ENOENT)
		rc = -1;
	return rc;
}

/* `rm -rf DIR`: 0, or -1 when something could not be removed. A directory that is already
 * gone is not an error. */
static inline int gw_test_tmpdir_remove(const char *dir)
{
	return gw_test_rm_at(AT_FDCWD, dir);
}

static inline void gw_test_tmp_at_exit(void)
{
	struct gw_test_tmp_registry *r = gw_test_tmp_registry();

	/* a child that returns from main instead of calling _exit must not take the parent's
	 * directories from under it */
	if (getpid() != r->owner)
		return;
	if (getenv("GW_TEST_KEEP_TMP")) {
		for (int i = 0; i < r->n; i++)
			if (access(r->dirs[i], F_OK) == 0)
				fprintf(stderr, "kept %s (GW_TEST_KEEP_TMP)\n", r->dirs[i]);
		return;
	}
	for (int i = 0; i < r->n; i++)
		if (gw_test_tmpdir_remove(r->dirs[i]) < 0)
			fprintf(stderr, "cannot remove %s: %s\n", r->dirs[i], strerror(errno));
}

/* Makes a fresh directory $TMPDIR/gw-TAG-XXXXXX (or under /tmp), its name in OUT, and
 * registers it for removal at exit. 0, or -1 with errno (ENAMETOOLONG when OUT is too small,
 * ENOSPC when a program asks for more than GW_TEST_TMP_MAX directories). */
static inline int gw_test_tmpdir(char *out, size_t size, const char *tag)
{
	struct gw_test_tmp_registry *r = gw_test_tmp_registry();
	const char *base = getenv("TMPDIR");
	int n;

	if (!base || !*base)
		base = "/tmp";
	if (r->n == GW_TEST_TMP_MAX) {
		errno = ENOSPC;
		return -1;
	}
	n = snprintf(out, size, "%s/gw-%s-XXXXXX", base, tag);
	if (n < 0 || (size_t)n >= size || (size_t)n >= sizeof r->dirs[0]) {
		errno = ENAMETOOLONG;
		return -1;
	}
	if (!mkdtemp(out))
		return -1;
	if (r->n == 0) {
		r->owner = getpid();
		if (atexit(gw_test_tmp_at_exit) != 0) {
			rmdir(out);
			errno = ENOMEM;
			return -1;
		}
	}
	memcpy(r->dirs[r->n++], out, (size_t)n + 1);
	return 0;
}

/* DIR/NAME in BUF (SIZE bytes), which it returns. A path that does not fit ends the program
 * with a message: a truncated name would make a test read or write some other file. */
static inline char *gw_test_path(const char *dir, const char *name, char *buf, size_t size)
{
	int n = snprintf(buf, size, "%s/%s", dir, name);

	if (n < 0 || (size_t)n >= size) {
		fprintf(stderr, "gw_test_path: %s/%s does not fit in %zu bytes\n", dir, name, size);
		abort();
	}
	return buf;
}

#endif
