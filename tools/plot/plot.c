/* The steps every kind of picture shares (plot.h). */
#include "plot.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "dsp/tacho.h"

static void init(struct gw_plot *p, const struct gw_plot_args *a)
{
	memset(p, 0, sizeof *p);
	p->a = a;
}

int gw_plot_open_recording(struct gw_plot *p, const struct gw_plot_args *a)
{
	int st;

	init(p, a);
	st = gw_cli_check_input(a->input);
	if (st)
		return st;
	st = gw_filerun_open(a->input, a->config, &p->rec);
	if (st)
		return st;
	p->has_rec = true;
	p->sensor = gw_filerun_sensor(&p->rec, a->sensor);
	return p->sensor < 0 ? gw_filerun_sensor_status(p->sensor) : GW_EXIT_OK;
}

int gw_plot_open_text(struct gw_plot *p, const struct gw_plot_args *a)
{
	init(p, a);
	if (gw_cli_check_input(a->input))
		return GW_EXIT_FAILURE;
	p->in = fopen(a->input, "r");
	if (!p->in) {
		fprintf(stderr, GW_PLOT_WHO ": %s: %s\n", a->input, strerror(errno));
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

int gw_plot_begin(struct gw_plot *p)
{
	const struct gw_plot_args *a = p->a;
	const char *base = strrchr(a->input, '/');
	char err[GW_ERR_MAX], title[512];

	if (gw_gp_begin(a->output, a->width, a->height, a->data_dir, &p->g, err) < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s\n", err);
		return GW_EXIT_FAILURE;
	}
	p->sc = gw_gp_script(p->g);
	if (!a->title)
		snprintf(title, sizeof title, "%s: %s", a->kind, base ? base + 1 : a->input);
	gw_gp_quote(a->title ? a->title : title, p->title, sizeof p->title);
	return GW_EXIT_OK;
}

FILE *gw_plot_data(struct gw_plot *p, const char *name)
{
	char err[GW_ERR_MAX];
	FILE *f = gw_gp_data(p->g, name, err);

	if (!f)
		fprintf(stderr, GW_PLOT_WHO ": %s\n", err);
	return f;
}

int gw_plot_finish(struct gw_plot *p)
{
	char err[GW_ERR_MAX];
	int r = gw_gp_run(p->g, err);

	gw_gp_end(p->g);
	p->g = NULL;
	p->sc = NULL;
	if (r < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s\n", err);
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

void gw_plot_close(struct gw_plot *p)
{
	gw_gp_end(p->g);
	p->g = NULL;
	if (p->has_rec)
		gw_filerun_close(&p->rec);
	p->has_rec = false;
	if (p->in)
		fclose(p->in);
	p->in = NULL;
}

void gw_plot_tacho_opts(const struct gw_filerun *rec, struct gw_tacho_opts *to)
{
	gw_tacho_opts_default(to);
	to->rate_hz = rec->rate_hz;
	to->threshold_v = rec->cfg.tacho.threshold_v;
	to->hysteresis_v = rec->cfg.tacho.hysteresis_v;
	to->pulses_per_rev = rec->cfg.tacho.pulses_per_rev;
}
