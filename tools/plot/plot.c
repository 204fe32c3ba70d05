/* The plumbing every kind of picture shares (plot.h). */
#include "plot.h"

#include <stdio.h>
#include <string.h>

const char *gw_plot_title(const struct gw_plot_args *a, char *buf, size_t size)
{
	const char *base = strrchr(a->input, '/');

	if (a->title)
		return a->title;
	snprintf(buf, size, "%s: %s", a->kind, base ? base + 1 : a->input);
	return buf;
}

int gw_plot_finish(struct gw_gp *g)
{
	char err[GW_ERR_MAX];
	int r = gw_gp_run(g, err);

	gw_gp_end(g);
	if (r < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s\n", err);
		return 1;
	}
	return 0;
}

int gw_plot_open(const struct gw_plot_args *a, struct gw_gp **g)
{
	char err[GW_ERR_MAX];

	if (gw_gp_begin(a->output, a->width, a->height, a->data_dir, g, err) < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s\n", err);
		return 1;
	}
	return 0;
}

FILE *gw_plot_data(struct gw_gp *g, const char *name)
{
	char err[GW_ERR_MAX];
	FILE *f = gw_gp_data(g, name, err);

	if (!f)
		fprintf(stderr, GW_PLOT_WHO ": %s\n", err);
	return f;
}
