#include "plot_gp.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

struct gw_gp {
	char dir[PATH_MAX];
	bool temporary;
	FILE *script;
	char script_path[PATH_MAX + 16];
	char quoted[2 * PATH_MAX + 8];
};

const char *gw_gp_quote(const char *s, char *buf, size_t size)
{
	size_t o = 0;

	if (size < 3)
		return "''";
	buf[o++] = '\'';
	for (; *s && o + 3 < size; s++) {
		if (*s == '\'')
			buf[o++] = '\'';
		buf[o++] = *s;
	}
	buf[o++] = '\'';
	buf[o] = '\0';
	return buf;
}

int gw_gp_parse_size(const char *s, int *width, int *height)
{
	char *end;
	long w, h;

	errno = 0;
	w = strtol(s, &end, 10);
	if (end == s || (*end != 'x' && *end != 'X') || errno)
		return -EINVAL;
	s = end + 1;
	h = strtol(s, &end, 10);
	if (end == s || *end || errno || w < 16 || h < 16 || w > 10000 || h > 10000)
		return -EINVAL;
	*width = (int)w;
	*height = (int)h;
	return 0;
}

int gw_gp_begin(const char *png, int width, int height, const char *data_dir,
		struct gw_gp **out, char err[GW_ERR_MAX])
{
	struct gw_gp *g = calloc(1, sizeof *g);
	char q[2 * PATH_MAX + 8];
	int r = 0;

	if (!g)
		return -ENOMEM;
	if (data_dir) {
		if (snprintf(g->dir, sizeof g->dir, "%s", data_dir) >= (int)sizeof g->dir) {
			snprintf(err, GW_ERR_MAX, "%.200s...: path too long", data_dir);
			r = -ENAMETOOLONG;
			goto fail;
		}
		if (mkdir(g->dir, 0755) < 0 && errno != EEXIST) {
			r = -errno;
			snprintf(err, GW_ERR_MAX, "%.300s: cannot create the data directory: %s",
				 data_dir, strerror(errno));
			goto fail;
		}
	} else {
		const char *tmp = getenv("TMPDIR");

		snprintf(g->dir, sizeof g->dir, "%s/gearwatch-plot.XXXXXX", tmp && *tmp ? tmp : "/tmp");
		if (!mkdtemp(g->dir)) {
			r = -errno;
			snprintf(err, GW_ERR_MAX, "%.300s: cannot create a temporary directory: %s",
				 g->dir, strerror(errno));
			goto fail;
		}
		g->temporary = true;
	}
	snprintf(g->script_path, sizeof g->script_path, "%s/plot.gp", g->dir);
	g->script = fopen(g->script_path, "w");
	if (!g->script) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "%.300s: %s", g->script_path, strerror(errno));
		goto fail;
	}
	fprintf(g->script, "# written by gearwatch plot; rerun with: gnuplot plot.gp\n"
			   "set terminal pngcairo size %d,%d noenhanced font 'DejaVu Sans,9' "
			   "linewidth 1\n"
			   "set output %s\n"
			   "set encoding utf8\n"
			   "set grid lc rgb '#dddddd'\n"
			   "set key top right font ',8' box opaque\n",
		width, height, gw_gp_quote(png, q, sizeof q));
	*out = g;
	return 0;
fail:
	gw_gp_end(g);
	return r;
}

FILE *gw_gp_data(struct gw_gp *g, const char *name, char err[GW_ERR_MAX])
{
	char path[PATH_MAX + 64];
	FILE *f;

	snprintf(path, sizeof path, "%s/%s", g->dir, name);
	f = fopen(path, "w");
	if (!f)
		snprintf(err, GW_ERR_MAX, "%.300s: %s", path, strerror(errno));
	return f;
}

const char *gw_gp_file(struct gw_gp *g, const char *name)
{
	char path[PATH_MAX + 64];

	snprintf(path, sizeof path, "%s/%s", g->dir, name);
	return gw_gp_quote(path, g->quoted, sizeof g->quoted);
}

FILE *gw_gp_script(struct gw_gp *g)
{
	return g->script;
}

/* The first line of gnuplot's log that looks like an error (gnuplot prints the offending
 * script line, a caret line, then "plot.gp", line N: message). */
static void first_error(const char *log, char err[GW_ERR_MAX])
{
	FILE *f = fopen(log, "r");
	char line[400];

	snprintf(err, GW_ERR_MAX, "gnuplot failed (see %.300s)", log);
	if (!f)
		return;
	while (fgets(line, sizeof line, f)) {
		if (strstr(line, "line ") && strchr(line, ':')) {
			line[strcspn(line, "\n")] = '\0';
			snprintf(err, GW_ERR_MAX, "gnuplot: %s", line);
			break;
		}
	}
	fclose(f);
}

int gw_gp_run(struct gw_gp *g, char err[GW_ERR_MAX])
{
	char log[PATH_MAX + 16];
	int status;
	pid_t pid;

	if (!g->script)
		return -EINVAL;
	fputs("unset output\n", g->script);
	if (fclose(g->script) != 0) {
		g->script = NULL;
		snprintf(err, GW_ERR_MAX, "%.300s: write failed", g->script_path);
		return -EIO;
	}
	g->script = NULL;
	snprintf(log, sizeof log, "%s/gnuplot.log", g->dir);
	pid = fork();
	if (pid < 0) {
		snprintf(err, GW_ERR_MAX, "cannot start gnuplot: %s", strerror(errno));
		return -errno;
	}
	if (pid == 0) {
		int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);

		if (fd >= 0) {
			dup2(fd, STDOUT_FILENO);
			dup2(fd, STDERR_FILENO);
		}
		execlp("gnuplot", "gnuplot", g->script_path, (char *)NULL);
		_exit(127);
	}
	while (waitpid(pid, &status, 0) < 0)
		if (errno != EINTR) {
			snprintf(err, GW_ERR_MAX, "waiting for gnuplot: %s", strerror(errno));
			return -errno;
		}
	if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
		snprintf(err, GW_ERR_MAX, "gnuplot is not installed (Debian package gnuplot-nox)");
		return -ENOENT;
	}
	if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
		first_error(log, err);
		return -EIO;
	}
	return 0;
}

static void remove_dir(const char *dir)
{
	DIR *d = opendir(dir);
	const struct dirent *e;
	char path[PATH_MAX + 300];

	if (!d)
		return;
	while ((e = readdir(d))) {
		if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
			continue;
		snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
		unlink(path);
	}
	closedir(d);
	rmdir(dir);
}

void gw_gp_end(struct gw_gp *g)
{
	if (!g)
		return;
	if (g->script)
		fclose(g->script);
	if (g->temporary)
		remove_dir(g->dir);
	free(g);
}
