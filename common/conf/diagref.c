#include "diagref.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

int gw_diagref_load(const struct gw_config *cfg, const char *baseline, const char *signatures,
		    struct gw_diagref *out, char err[GW_ERR_MAX])
{
	int r;

	memset(out, 0, sizeof *out);
	snprintf(out->baseline_path, sizeof out->baseline_path, "%s",
		 baseline ? baseline : cfg->baseline_path);
	if (signatures)
		snprintf(out->signatures_path, sizeof out->signatures_path, "%s", signatures);
	else
		gw_config_signatures_path(cfg, out->signatures_path, sizeof out->signatures_path);
	if (out->baseline_path[0]) {
		r = gw_baseline_load(out->baseline_path, &cfg->gearbox, &out->base, err);
		if (r == -ENOMSG) {
			snprintf(out->note, sizeof out->note, "%.400s: the diagnosis compares with "
				 "the model instead", err);
			err[0] = '\0';
		} else if (r < 0) {
			goto fail;
		}
	}
	if (out->signatures_path[0]) {
		r = gw_sig_load(out->signatures_path, &cfg->gearbox, &out->sig, err);
		if (r < 0)
			goto fail;
	}
	return 0;
fail:
	gw_diagref_free(out);
	return r;
}

void gw_diagref_free(struct gw_diagref *r)
{
	gw_baseline_free(r->base);
	gw_sig_free(r->sig);
	r->base = NULL;
	r->sig = NULL;
}
