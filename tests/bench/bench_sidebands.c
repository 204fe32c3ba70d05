/* The sideband table of the model (docs/performance.md shows it as make bench prints it): for each condition and severity, the
 * strongest family-only line of the planet-fault and sun-fault families in carrier orders
 * 40-90 and the family's total power, in dB re the mesh line (the strongest integer order of
 * 60-70: 66 for this rig, since the GMF itself cancels at a ring sensor, docs/theory.md §3).
 * Shipped rig, 890 rpm, 600 N m, ring_a, 48 carrier revolutions (16.4 s) after 0.5 s,
 * 1400 samples per revolution (gw_test_spectrum.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "../unit/gw_test_spectrum.h"
#include "conf/config.h"
#include "model.h"
#include "profile.h"

int main(void)
{
	static const struct {
		enum gw_condition c;
		double sev;
	} runs[] = {
		{ GW_COND_HEALTHY, 0 }, { GW_COND_SPALL, 1.0 }, { GW_COND_SPALL, 0.2 },
		{ GW_COND_CRACK, 1.0 }, { GW_COND_CRACK, 0.2 }, { GW_COND_COMBINED, 1.0 },
		{ GW_COND_COMBINED, 0.2 },
	};
	const double fc = 890.0 / 60 * 16 / 81, rate = 1400 * fc, revs = 48;
	const size_t skip = (size_t)(0.5 * rate), n = (size_t)lround(revs * 1400);
	struct gw_config cfg;
	struct gw_profile *p;
	char err[GW_ERR_MAX];

	if (gw_config_load("etc/gearwatch.conf", &cfg, err) < 0 ||
	    gw_profile_parse("steady:890", &p, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return 1;
	}
	printf("bench_sidebands: dB re the mesh line (order 66), carrier orders 40-90, ring_a\n");
	printf("  %-9s %8s %11s %11s %11s %11s %9s\n", "condition", "severity", "planet max",
	       "planet sum", "sun max", "sun sum", "GMF(65)");
	for (size_t r = 0; r < sizeof runs / sizeof runs[0]; r++) {
		struct gw_sim_opts o;
		struct gw_model *m;
		struct gw_order_spectrum s;

		gw_sim_opts_default(&o);
		o.profile = p;
		o.condition = runs[r].c;
		o.spall_severity = o.crack_severity = runs[r].sev;
		o.rate_hz = rate;
		if (gw_model_new(&cfg, &o, &m, err) < 0) {
			fprintf(stderr, "%s\n", err);
			return 1;
		}
		const size_t nc = gw_model_channels(m);
		float *buf = malloc((skip + n) * nc * sizeof *buf);
		double *x = malloc(n * sizeof *x);

		if (!buf || !x || gw_model_run(m, buf, skip + n) < 0)
			return 1;
		for (size_t i = 0; i < n; i++)
			x[i] = buf[(skip + i) * nc];
		if (gw_order_spectrum_compute(x, n, revs, &s) < 0)
			return 1;
		double ref = 0, pm, ps, sm, ss;

		for (int k = 60; k <= 70; k++)
			ref = fmax(ref, gw_order_amp(&s, k));
		gw_test_comb_level(&s, GW_TEST_COMB_PLANET, 40, 90, ref, &pm, &ps);
		gw_test_comb_level(&s, GW_TEST_COMB_SUN, 40, 90, ref, &sm, &ss);
		printf("  %-9s %8.1f %11.1f %11.1f %11.1f %11.1f %9.1f\n",
		       gw_condition_name(runs[r].c), runs[r].sev, pm, ps, sm, ss,
		       20 * log10(gw_order_amp(&s, 65) / ref));
		gw_order_spectrum_free(&s);
		free(buf);
		free(x);
		gw_model_free(m);
	}
	printf("  (below -150 dB: absent, numerical floor)\n");
	gw_profile_free(p);
	return 0;
}
