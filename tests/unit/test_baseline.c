/* Healthy baseline: median / MAD by hand, speed bins and their fallbacks, the file's round
 * trip and its refusals; signature file round trip, grid look-ups and gearbox check. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>

#include "diag/baseline.h"
#include "diag/dfeat.h"
#include "diag/signature.h"
#include "gw_test_tmp.h"

static void test_median_mad(void **state)
{
	double odd[] = { 4, 1, 100, 3, 2 }, even[] = { 4, 1, 3, 2 }, one[] = { 7 };
	double m, s;

	(void)state;
	/* median 3, |x - 3| = 1 2 97 0 1 -> MAD 1 */
	gw_baseline_median_mad(odd, 5, &m, &s);
	assert_true(m == 3);
	assert_true(fabs(s - 1.4826) < 1e-12);
	/* median 2.5, |x - 2.5| = 1.5 .5 .5 1.5 -> MAD 1 */
	gw_baseline_median_mad(even, 4, &m, &s);
	assert_true(m == 2.5);
	assert_true(fabs(s - 1.4826) < 1e-12);
	gw_baseline_median_mad(one, 1, &m, &s);
	assert_true(m == 7 && s == 0);
	gw_baseline_median_mad(one, 0, &m, &s);
	assert_true(isnan(m) && isnan(s));
}

static void one_feature(struct gw_dvec *v, double rpm, double db)
{
	memset(v, 0, sizeof *v);
	v->rpm_mean = rpm;
	v->n = 1;
	snprintf(v->f[0].name, sizeof v->f[0].name, "ring_a.planet.m1k-1");
	v->f[0].key_at = 7;
	v->f[0].group = GW_DGROUP_PLANET;
	v->f[0].order = 62.29;
	v->f[0].db = db;
}

/* TAG.json in a fresh directory of its own */
static char *tmpfile_path(const char *tag)
{
	static char buf[4][PATH_MAX];
	static int i;
	char dir[PATH_MAX], name[64];
	char *p = buf[i++ % 4];

	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "baseline"), 0);
	snprintf(name, sizeof name, "%s.json", tag);
	return gw_test_path(dir, name, p, sizeof buf[0]);
}

static void test_bins_and_file(void **state)
{
	struct gw_gearbox gb, other;
	struct gw_baseline_learner *l = NULL;
	struct gw_baseline *h = NULL, *h2 = NULL;
	struct gw_dvec *v = malloc(sizeof *v);
	struct gw_feature named = { .name = "ring_a.rms", .value = 7.5 };
	const char *path = tmpfile_path("baseline");
	char err[GW_ERR_MAX];
	double c, s;

	(void)state;
	assert_non_null(v);
	gw_gearbox_default(&gb);
	assert_int_equal(gw_baseline_learner_new(&gb, 100, &l), 0);
	assert_int_equal(gw_baseline_learner_finish(l, &h), -ENODATA);
	/* 850-900 rpm: -30, -31, -29, -30 (median -30, MAD 0.5); 400 rpm: -50 x 2 (too few) */
	static const double near890[] = { -30, -31, -29, -30 };

	for (int i = 0; i < 4; i++) {
		one_feature(v, 880 + i, near890[i]);
		assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), 0);
	}
	for (int i = 0; i < 2; i++) {
		one_feature(v, 410, -50);
		assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), 0);
	}
	assert_int_equal(gw_baseline_learner_blocks(l), 6);
	assert_int_equal(gw_baseline_learner_finish(l, &h), 0);
	gw_baseline_learner_free(l);

	assert_int_equal(gw_baseline_lookup(h, "ring_a.planet.m1k-1", 890, &c, &s), 0);
	assert_true(c == -30 && fabs(s - 0.5 * 1.4826) < 1e-12);
	/* 1050 rpm: the 800-900 bin is 150 rpm away, within two bin widths */
	assert_int_equal(gw_baseline_lookup(h, "ring_a.planet.m1k-1", 1050, &c, &s), 0);
	assert_true(c == -30);
	/* 410 rpm: its bin has 2 < GW_BASELINE_MIN_BLOCKS blocks and 800 is too far: all speeds,
	 * median of -50 -50 -31 -30 -30 -29 = -30.5 */
	assert_int_equal(gw_baseline_lookup(h, "ring_a.planet.m1k-1", 410, &c, &s), 0);
	assert_true(c == -30.5);
	assert_int_equal(gw_baseline_lookup(h, "ring_a.sun.m1k-1", 890, &c, &s), -ENOENT);

	assert_int_equal(gw_baseline_save(h, "/nonexistent/b.json", err), -EIO);
	assert_non_null(strstr(err, "/nonexistent/b.json: cannot write the baseline: "));
	assert_int_equal(gw_baseline_save(h, path, err), 0);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), 0);
	assert_int_equal(gw_baseline_blocks(h2), 6);
	assert_int_equal(gw_baseline_lookup(h2, "ring_a.planet.m1k-1", 890, &c, &s), 0);
	assert_true(c == -30 && fabs(s - 0.5 * 1.4826) < 1e-5);
	gw_baseline_free(h2);

	other = gb;
	other.zr = 62;
	assert_int_equal(gw_baseline_load(path, &other, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "another gearbox"));
	assert_non_null(strstr(err, "ring 65"));
	assert_non_null(strstr(err, "ring 62"));

	FILE *f = fopen(path, "w");

	assert_non_null(f);
	fputs("{ \"features\": { \"ring_a.rms\": 1 } }\n", f);
	fclose(f);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -ENOMSG);
	f = fopen(path, "w");
	fputs("{ \"format\": \"gearwatch-baseline\", \"version\": 2 }\n", f);
	fclose(f);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "version 2"));
	f = fopen(path, "w");
	fputs("{ \"format\": \"gearwatch-baseline\",\n \"version\": 1,", f);
	fclose(f);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, ":2:"));
	gw_baseline_free(h);
	free(v);
}

static void one_line(struct gw_sig_block *b, double db)
{
	b->n = 1;
	snprintf(b->line[0].key, sizeof b->line[0].key, "planet.m1k-1j+1");
	b->line[0].order = 63.2917;
	b->line[0].pow = pow(10, db / 10);
}

static void test_signature_file(void **state)
{
	struct gw_gearbox gb, other;
	struct gw_signatures *s = NULL, *s2 = NULL;
	struct gw_sig_block *v = malloc(2 * sizeof *v);
	const struct gw_sig_run *runs[4];
	const char *path = tmpfile_path("sig");
	char err[GW_ERR_MAX];
	double rpm, load;
	FILE *fp;

	(void)state;
	assert_non_null(v);
	gw_gearbox_default(&gb);
	assert_int_equal(gw_sig_resolution_revs(&gb), 48);  /* lcm(16, 24) */
	assert_int_equal(gw_sig_new(&gb, &s), 0);
	/* the mean power over blocks: -60 and -58 dB give 10 log10((1e-6 + 10^-5.8) / 2) */
	one_line(&v[0], -60);
	one_line(&v[1], -58);
	assert_int_equal(gw_sig_add_run(s, GW_SIG_HEALTHY, 0, 0, 890, 600, v, 2), 0);
	one_line(&v[0], -20);
	assert_int_equal(gw_sig_add_run(s, GW_SIG_SPALL, 1, 0, 890, 600, v, 1), 0);
	one_line(&v[0], -40);
	assert_int_equal(gw_sig_add_run(s, GW_SIG_SPALL, 0.25, 0, 890, 600, v, 1), 0);
	one_line(&v[0], -70);
	assert_int_equal(gw_sig_add_run(s, GW_SIG_SPALL, 1, 0, 500, 600, v, 1), 0);
	assert_int_equal(gw_sig_finish(s), -ENOENT);   /* the 500 rpm spall has no healthy */
	one_line(&v[0], -75);
	assert_int_equal(gw_sig_add_run(s, GW_SIG_HEALTHY, 0, 0, 500, 600, v, 1), 0);
	assert_int_equal(gw_sig_finish(s), 0);
	assert_true(fabs(10 * log10(s->runs[0].pow[0]) + 58.886) < 1e-3);
	/* excess over healthy: 1e-2 - 1.2924e-6 */
	assert_true(fabs(s->runs[1].excess[0] - (1e-2 - 1.29245e-6)) < 1e-9);
	assert_true(s->runs[0].excess[0] == 0);
	assert_int_equal(gw_sig_save(s, "/nonexistent/s.json", err), -EIO);
	assert_non_null(strstr(err, "/nonexistent/s.json: cannot write the signatures: "));
	assert_int_equal(gw_sig_save(s, path, err), 0);
	assert_int_equal(gw_sig_load(path, &gb, &s2, err), 0);
	assert_int_equal(s2->n_runs, 5);
	assert_int_equal(gw_sig_key_index(s2, "planet.m1k-1j+1"), 0);
	assert_true(s2->named[0] && !s2->envelope[0]);
	assert_true(fabs(s2->orders[0] - 63.2917) < 1e-9);
	assert_int_equal(gw_sig_nearest_op(s2, 700, NAN, &rpm, &load), 0);
	assert_true(rpm == 500 || rpm == 890);
	assert_int_equal(gw_sig_nearest_op(s2, 800, NAN, &rpm, &load), 0);
	assert_true(rpm == 890 && load == 600);
	/* sorted by severity; dB kept to 0.01 in the file */
	assert_int_equal(gw_sig_runs_at(s2, GW_SIG_SPALL, 890, 600, runs, 4), 2);
	assert_true(runs[0]->spall_severity == 0.25 && runs[1]->spall_severity == 1);
	assert_true(fabs(10 * log10(runs[1]->excess[0]) + 20) < 0.006);
	other = gb;
	other.n_planets = 4;
	other.zr = 64;
	gw_sig_free(s2);
	s2 = NULL;
	assert_int_equal(gw_sig_load(path, &other, &s2, err), -EINVAL);
	assert_non_null(strstr(err, "another gearbox"));
	/* a version 1 file: refused, with how to make it again */
	fp = fopen(path, "w");
	assert_non_null(fp);
	fputs("{\"format\": \"gearwatch-signatures\", \"version\": 1, \"keys\": []}\n", fp);
	fclose(fp);
	assert_int_equal(gw_sig_load(path, &gb, &s2, err), -EINVAL);
	assert_non_null(strstr(err, path));
	assert_non_null(strstr(err, "signature version 1, this gearwatch reads version 2"));
	assert_non_null(strstr(err, "valid only for the block length it was made with"));
	assert_non_null(strstr(err, "gearwatch signatures -c CONFIG -o "));
	gw_sig_free(s);
	free(v);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_median_mad),
		cmocka_unit_test(test_bins_and_file),
		cmocka_unit_test(test_signature_file),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
