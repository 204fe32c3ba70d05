/* Healthy baseline: median / MAD by hand, per speed bin and block length, the sweep rule,
 * interpolation between learned neighbours of one length and "not learned" elsewhere, the
 * file's round trip (older versions refused) and its refusals; signature file round trip, grid look-ups and gearbox check. */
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
#include <jansson.h>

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
	v->rpm_mean = v->rpm_min = v->rpm_max = rpm;
	v->bins_per_order = 48;
	v->n = 1;
	snprintf(v->f[0].name, sizeof v->f[0].name, "ring_a.planet.m1k-1");
	v->f[0].key_at = 7;
	v->f[0].group = GW_DGROUP_PLANET;
	v->f[0].order = 62.29;
	v->f[0].db = db;
}

/* one_feature and a second line, ring_a.sun.m1k+1 at db2 */
static void two_features(struct gw_dvec *v, double rpm, double db, double db2)
{
	one_feature(v, rpm, db);
	v->n = 2;
	snprintf(v->f[1].name, sizeof v->f[1].name, "ring_a.sun.m1k+1");
	v->f[1].key_at = 7;
	v->f[1].group = GW_DGROUP_SUN;
	v->f[1].order = 69.06;
	v->f[1].db = db2;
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

#define PL "ring_a.planet.m1k-1"
#define SU "ring_a.sun.m1k+1"
#define SD(mad) ((mad) * 1.4826)

/* The learner's baseline into *h (the learner freed), and *h2 as read back from path. */
static void learn_and_reload(struct gw_baseline_learner *l, const struct gw_gearbox *gb,
			     const char *path, struct gw_baseline **h, struct gw_baseline **h2)
{
	char err[GW_ERR_MAX];

	assert_int_equal(gw_baseline_learner_finish(l, h), 0);
	gw_baseline_learner_free(l);
	if (gw_baseline_save(*h, path, err) < 0 || gw_baseline_load(path, gb, h2, err) < 0)
		fail_msg("%s", err);
}

static void expect_at(const struct gw_baseline *h, const char *name, double rpm, double centre,
		      double spread)
{
	double c = NAN, s = NAN;

	assert_int_equal(gw_baseline_lookup(h, name, rpm, 48, false, &c, &s), 0);
	if (fabs(c - centre) > 1e-5 || fabs(s - spread) > 1e-5)
		fail_msg("%s at %g rpm: centre %g spread %g, expected %g and %g", name, rpm, c, s,
			 centre, spread);
}

static void expect_not_learned(const struct gw_baseline *h, double rpm, double lo,
			       size_t blocks)
{
	struct gw_baseline_ref ref;
	double c, s;

	assert_int_equal(gw_baseline_lookup(h, PL, rpm, 48, false, &c, &s), -ERANGE);
	gw_baseline_ref_at(h, rpm, 48, false, &ref);
	assert_false(ref.learned);
	assert_true(ref.bin.rpm_lo == lo && ref.bin.rpm_hi == lo + 100);
	assert_true(ref.bin.carrier_revs == 48);
	assert_int_equal(ref.bin.blocks, blocks);
}

/* Per-bin medians and spreads by hand, the sweep rule, interpolation only between learned
 * neighbours, and "not learned" wherever the speed's own bin has fewer than 3 blocks. */
static void check_bins(const struct gw_baseline *h)
{
	/* 800-900: -30 -31 -29 -30: median -30, |x + 30| = 0 1 1 0, MAD 0.5 */
	expect_at(h, PL, 850, -30, SD(0.5));
	/* 820: below the centre, but 700-800 has 1 block: the own bin alone */
	expect_at(h, PL, 820, -30, SD(0.5));
	/* 900-1000: -20 -22 -27: median -22, |x + 22| = 2 0 5, MAD 2. 875 lies a quarter of
	 * the way from 850 to 950: -30 + 0.25 x 8, spread the larger */
	expect_at(h, PL, 875, -28, SD(2));
	expect_at(h, PL, 900, -26, SD(2));
	expect_at(h, PL, 950, -22, SD(2));
	expect_at(h, PL, 990, -22, SD(2));   /* above the last learned centre: no extrapolation */
	/* the sun line is only in 900-1000 (-40 -41 -45: median -41, MAD 1): there alone,
	 * also below its centre (800-900 has no value of it); at 875 its own bin has none */
	expect_at(h, SU, 960, -41, SD(1));
	expect_at(h, SU, 910, -41, SD(1));
	double c, s;

	assert_int_equal(gw_baseline_lookup(h, SU, 875, 48, false, &c, &s), -ENOENT);
	assert_int_equal(gw_baseline_lookup(h, "ring_a.ring.m1k-1", 850, 48, false, &c, &s), -ENOENT);
	/* learned at 48 revolutions only: a 16-revolution block at 850 rpm is not learned */
	assert_int_equal(gw_baseline_lookup(h, PL, 850, 16, false, &c, &s), -ERANGE);
	/* 400-500 has 2 blocks, 700-800 one (the sweep of exactly one bin width), 1000-1100 and
	 * 500-600 none: never the nearest bin, never all speeds */
	expect_not_learned(h, 410, 400, 2);
	/* the sweep's block varies: a steady block at 750 has no bin, a varying one its 1 */
	expect_not_learned(h, 750, 700, 0);
	struct gw_baseline_ref vref;

	gw_baseline_ref_at(h, 750, 48, true, &vref);
	assert_false(vref.learned);
	assert_true(vref.bin.rpm_lo == 700 && vref.bin.varying && vref.bin.blocks == 1);
	expect_not_learned(h, 1000, 1000, 0);
	expect_not_learned(h, 1050, 1000, 0);
	expect_not_learned(h, 550, 500, 0);

	struct gw_baseline_bin_info bins[8];
	char text[256];

	assert_int_equal(gw_baseline_bins(h, bins, 8), 4);
	assert_true(bins[0].rpm_lo == 400 && bins[0].blocks == 2 && !bins[0].learned);
	assert_true(bins[1].rpm_lo == 700 && bins[1].blocks == 1 && !bins[1].learned);
	assert_true(bins[2].rpm_lo == 800 && bins[2].rpm_hi == 900 && bins[2].blocks == 4 &&
		    bins[2].learned);
	assert_true(bins[3].rpm_lo == 900 && bins[3].blocks == 3 && bins[3].learned);
	assert_true(bins[3].carrier_revs == 48);
	gw_baseline_learned_text(h, text, sizeof text);
	assert_string_equal(text, "800-1000 rpm at 48 revs");
	gw_baseline_bins_text(bins, 4, text, sizeof text);
	assert_string_equal(text, "400-500 rpm 48 revs 2 blocks (not learned), 700-800 rpm 48 revs "
			    "varying 1 block (not learned), 800-900 rpm 48 revs 4 blocks, 900-1000 "
			    "rpm 48 revs 3 blocks");
	assert_int_equal(gw_baseline_blocks(h), 10);
	assert_int_equal(gw_baseline_skipped(h), 2);
}

static void write_text(const char *path, const char *text)
{
	FILE *f = fopen(path, "w");

	assert_non_null(f);
	fputs(text, f);
	fclose(f);
}

static void test_bins_and_file(void **state)
{
	struct gw_gearbox gb, other;
	struct gw_baseline_learner *l = NULL;
	struct gw_baseline *h = NULL, *h2 = NULL;
	struct gw_dvec *v = malloc(sizeof *v);
	struct gw_feature named = { .name = "ring_a.rms", .value = 7.5 };
	struct gw_baseline_bin_info lb[8];
	const char *path = tmpfile_path("baseline");
	char err[GW_ERR_MAX];
	static const double near890[] = { -30, -31, -29, -30 }, near950[] = { -20, -22, -27 },
			    sun950[] = { -40, -41, -45 };

	(void)state;
	assert_non_null(v);
	gw_gearbox_default(&gb);
	assert_int_equal(gw_baseline_learner_new(&gb, 100, &l), 0);
	assert_int_equal(gw_baseline_learner_finish(l, &h), -ENODATA);
	for (int i = 0; i < 4; i++) {
		one_feature(v, 880 + i, near890[i]);
		assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), 0);
	}
	for (int i = 0; i < 3; i++) {
		two_features(v, 950 + i, near950[i], sun950[i]);
		assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), 0);
	}
	for (int i = 0; i < 2; i++) {
		one_feature(v, 410, -50);
		assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), 0);
	}
	/* a run-up block over 700-800 (one bin width) is learned by its mean, 750 */
	one_feature(v, 750, -35);
	v->rpm_min = 700;
	v->rpm_max = 800;
	assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), 0);
	/* one over 640-760 (wider than a bin) is skipped, whatever its mean and level */
	one_feature(v, 700, 99);
	v->rpm_min = 640;
	v->rpm_max = 760;
	assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), GW_BASELINE_SKIPPED);
	one_feature(v, NAN, 99);
	assert_int_equal(gw_baseline_learner_add(l, v, &named, 1), GW_BASELINE_SKIPPED);
	assert_int_equal(gw_baseline_learner_blocks(l), 10);
	assert_int_equal(gw_baseline_learner_skipped(l), 2);
	/* the live count: the bins so far, by speed, and which are learned */
	assert_int_equal(gw_baseline_learner_bins(l, lb, 2), 4);
	assert_true(lb[0].rpm_lo == 400 && lb[0].blocks == 2 && !lb[0].learned);
	assert_true(lb[1].rpm_lo == 700 && lb[1].blocks == 1 && !lb[1].learned);
	assert_int_equal(gw_baseline_learner_bins(l, lb, 8), 4);
	assert_true(lb[3].rpm_lo == 900 && lb[3].blocks == 3 && lb[3].learned);
	json_t *bj = gw_baseline_bins_json(lb, 4);

	assert_int_equal(json_array_size(bj), 4);
	assert_true(json_is_false(json_object_get(json_array_get(bj, 1), "learned")));
	assert_int_equal(json_integer_value(json_object_get(json_array_get(bj, 3), "blocks")), 3);
	json_decref(bj);
	assert_int_equal(gw_baseline_learner_finish(l, &h), 0);
	gw_baseline_learner_free(l);
	assert_int_equal(gw_baseline_version(h), 5);
	check_bins(h);

	assert_int_equal(gw_baseline_save(h, "/nonexistent/b.json", err), -EIO);
	assert_non_null(strstr(err, "/nonexistent/b.json: cannot write the baseline: "));
	assert_int_equal(gw_baseline_save(h, path, err), 0);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), 0);
	check_bins(h2);
	gw_baseline_free(h2);
	h2 = NULL;

	/* version 2 (planet lines merged per sideband): refused, with how to learn it again */
	json_error_t jerr;
	json_t *root = json_load_file(path, 0, &jerr);

	assert_non_null(root);
	json_object_set_new(root, "version", json_integer(2));
	assert_int_equal(json_dump_file(root, path, 0), 0);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_null(h2);
	assert_non_null(strstr(err, ": baseline version 2, this gearwatch reads version 5 (older "
				"files name the planet lines of one sideband together"));
	assert_non_null(strstr(err, "learn it again with gearwatch baseline learn"));
	/* version 3 (every block length in one bin): refused, saying so */
	json_object_set_new(root, "version", json_integer(3));
	assert_int_equal(json_dump_file(root, path, 0), 0);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "version 3 put blocks of every length in one bin"));
	json_object_set_new(root, "version", json_integer(5));
	assert_int_equal(json_dump_file(root, path, 0), 0);
	/* bins out of order: refused with the bin named */
	json_t *bins = json_object_get(root, "bins");
	json_t *first = json_incref(json_array_get(bins, 0));

	json_array_remove(bins, 0);
	json_array_append_new(bins, first);
	assert_int_equal(json_dump_file(root, path, 0), 0);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "bins[3] (400-500 rpm, 48 revs)"));
	assert_non_null(strstr(err, "rising speed, then length"));
	/* a bin without its length */
	json_array_remove(bins, 3);
	json_object_del(json_array_get(bins, 0), "carrier_revs");
	assert_int_equal(json_dump_file(root, path, 0), 0);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "bins[0] must hold rpm_lo, rpm_hi, carrier_revs"));
	json_decref(root);

	assert_int_equal(gw_baseline_save(h, path, err), 0);
	other = gb;
	other.zr = 62;
	assert_int_equal(gw_baseline_load(path, &other, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "another gearbox"));
	assert_non_null(strstr(err, "ring 65"));
	assert_non_null(strstr(err, "ring 62"));

	write_text(path, "{ \"features\": { \"ring_a.rms\": 1 } }\n");
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -ENOMSG);
	write_text(path, "{ \"format\": \"gearwatch-baseline\", \"version\": 6 }\n");
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "baseline version 6, this gearwatch reads version 5: "
				    "learn it again with gearwatch baseline learn"));
	write_text(path, "{ \"format\": \"gearwatch-baseline\",\n \"version\": 3,");
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, ":2:"));
	gw_baseline_free(h);
	free(v);
}

/* Blocks of other lengths at the same speeds get bins of their own: a 48-revolution block is
 * never compared with what 8-revolution blocks read, nor interpolated with their bins. */
static void test_lengths(void **state)
{
	struct gw_gearbox gb;
	struct gw_baseline_learner *l = NULL;
	struct gw_baseline *h = NULL, *h2 = NULL;
	struct gw_dvec *v = malloc(sizeof *v);
	struct gw_baseline_bin_info bins[8];
	struct gw_baseline_ref ref;
	const char *path = tmpfile_path("lengths");
	char text[256];
	double c, s;
	/* 850 rpm: 48 revs at -30 -31 -29 (median -30, MAD 1), 8 revs at -20 -23 -21 -22
	 * (median -21.5, |x + 21.5| = 1.5 1.5 .5 .5: MAD 1); 950 rpm: 8 revs at -10 x 3 */
	static const double l48[] = { -30, -31, -29 }, l8[] = { -20, -23, -21, -22 };

	(void)state;
	assert_non_null(v);
	gw_gearbox_default(&gb);
	assert_int_equal(gw_baseline_learner_new(&gb, 100, &l), 0);
	/* the 8-revolution blocks first: the bins are listed by speed, then length, whatever
	 * order they came in; 8.0000001 revolutions are 8 */
	for (int i = 0; i < 4; i++) {
		one_feature(v, 850, l8[i]);
		v->bins_per_order = i == 2 ? 8.0000001 : 8;
		v->rpm_min = 846; /* within 1 %: steady blocks */
		v->rpm_max = 854;
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
	}
	for (int i = 0; i < 3; i++) {
		one_feature(v, 950, -10);
		v->bins_per_order = 8;
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
		one_feature(v, 850, l48[i]);
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
	}
	assert_int_equal(gw_baseline_learner_bins(l, bins, 8), 3);
	assert_true(bins[0].rpm_lo == 800 && bins[0].carrier_revs == 8 && bins[0].blocks == 4);
	assert_true(bins[1].rpm_lo == 800 && bins[1].carrier_revs == 48 && bins[1].blocks == 3);
	assert_true(bins[2].rpm_lo == 900 && bins[2].carrier_revs == 8 && bins[2].blocks == 3);
	learn_and_reload(l, &gb, path, &h, &h2);
	for (int k = 0; k < 2; k++) {
		const struct gw_baseline *b = k ? h2 : h;

		assert_int_equal(gw_baseline_lookup(b, PL, 850, 48, false, &c, &s), 0);
		assert_true(c == -30 && fabs(s - SD(1)) < 1e-9);
		assert_int_equal(gw_baseline_lookup(b, PL, 850, 8, false, &c, &s), 0);
		assert_true(c == -21.5 && fabs(s - SD(1)) < 1e-9);
		/* 875 at 8 revs: a quarter of the way to the 8-revolution neighbour at 950 */
		assert_int_equal(gw_baseline_lookup(b, PL, 875, 8, false, &c, &s), 0);
		assert_true(fabs(c - (-21.5 + 0.25 * 11.5)) < 1e-9 && fabs(s - SD(1)) < 1e-9);
		/* 875 at 48 revs: its own bin alone (900-1000 has no 48-revolution bin) */
		assert_int_equal(gw_baseline_lookup(b, PL, 875, 48, false, &c, &s), 0);
		assert_true(c == -30);
		/* 950 at 48 revs and 850 at 12: not learned, the bin says which length */
		assert_int_equal(gw_baseline_lookup(b, PL, 950, 48, false, &c, &s), -ERANGE);
		gw_baseline_ref_at(b, 850, 12, false, &ref);
		assert_false(ref.learned);
		assert_true(ref.bin.rpm_lo == 800 && ref.bin.carrier_revs == 12 && ref.bin.blocks == 0);
		gw_baseline_learned_text(b, text, sizeof text);
		assert_string_equal(text, "800-900 rpm at 48 revs; 800-1000 rpm at 8 revs");
	}
	gw_baseline_free(h);
	gw_baseline_free(h2);
	free(v);
}

/* Steady and varying blocks of one speed and length in bins of their own (medians by hand);
 * a steady block takes the varying bin only where its own is not learned, a varying block
 * never a steady one; the file keeps the kind; a version 4 file is refused, saying why. */
static void test_varying(void **state)
{
	struct gw_gearbox gb;
	struct gw_baseline_learner *l = NULL;
	struct gw_baseline *h = NULL, *h2 = NULL;
	struct gw_dvec *v = malloc(sizeof *v);
	struct gw_baseline_bin_info bins[8];
	const char *path = tmpfile_path("varying");
	char err[GW_ERR_MAX], text[256];
	double c, s;
	/* 850 rpm, 48 revs: steady -30 -31 -29 (median -30, MAD 1); varying (850 +/- 3 %)
	 * -20 -24 -22 (median -22, MAD 2); 950 rpm: varying only, -10 x 3 */
	static const double st[] = { -30, -31, -29 }, va[] = { -20, -24, -22 };

	(void)state;
	assert_non_null(v);
	assert_false(gw_baseline_speed_varies(889.9, 890.1, 890));
	assert_false(gw_baseline_speed_varies(885.6, 894.4, 890));   /* 0.99 % */
	assert_true(gw_baseline_speed_varies(863, 917, 890));        /* +/- 3 % */
	gw_gearbox_default(&gb);
	assert_int_equal(gw_baseline_learner_new(&gb, 100, &l), 0);
	for (int i = 0; i < 3; i++) {
		one_feature(v, 850, va[i]);
		v->rpm_min = 825;
		v->rpm_max = 875;
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
		one_feature(v, 850, st[i]);
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
		one_feature(v, 950, -10);
		v->rpm_min = 920;
		v->rpm_max = 980;
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
	}
	/* by speed, then length, steady before varying, whatever order they came in */
	assert_int_equal(gw_baseline_learner_bins(l, bins, 8), 3);
	assert_true(bins[0].rpm_lo == 800 && !bins[0].varying && bins[0].blocks == 3);
	assert_true(bins[1].rpm_lo == 800 && bins[1].varying && bins[1].blocks == 3);
	assert_true(bins[2].rpm_lo == 900 && bins[2].varying && bins[2].blocks == 3);
	json_t *bj = gw_baseline_bins_json(bins, 3);

	assert_true(json_is_false(json_object_get(json_array_get(bj, 0), "speed_varies")));
	assert_true(json_is_true(json_object_get(json_array_get(bj, 1), "speed_varies")));
	json_decref(bj);
	gw_baseline_bins_text(bins, 2, text, sizeof text);
	assert_string_equal(text, "800-900 rpm 48 revs 3 blocks, 800-900 rpm 48 revs varying 3 blocks");
	learn_and_reload(l, &gb, path, &h, &h2);
	for (int k = 0; k < 2; k++) {
		const struct gw_baseline *b = k ? h2 : h;

		assert_int_equal(gw_baseline_lookup(b, PL, 850, 48, false, &c, &s), 0);
		assert_true(c == -30 && fabs(s - SD(1)) < 1e-9);
		assert_int_equal(gw_baseline_lookup(b, PL, 850, 48, true, &c, &s), 0);
		assert_true(c == -22 && fabs(s - SD(2)) < 1e-9);
		/* 900 rpm varying: halfway from 850 to 950 among the varying bins only */
		assert_int_equal(gw_baseline_lookup(b, PL, 900, 48, true, &c, &s), 0);
		assert_true(fabs(c - (-22 + 0.5 * 12)) < 1e-9 && fabs(s - SD(2)) < 1e-9);
		/* 950 steady: no steady bin there, the varying one stands in */
		assert_int_equal(gw_baseline_lookup(b, PL, 950, 48, false, &c, &s), 0);
		assert_true(c == -10);
		gw_baseline_learned_text(b, text, sizeof text);
		assert_string_equal(text, "800-900 rpm at 48 revs; 800-1000 rpm at 48 revs varying");
	}
	gw_baseline_free(h2);
	h2 = NULL;
	/* a varying block never takes a steady bin: one with only steady blocks at 850 */
	assert_int_equal(gw_baseline_learner_new(&gb, 100, &l), 0);
	for (int i = 0; i < 3; i++) {
		one_feature(v, 850, st[i]);
		assert_int_equal(gw_baseline_learner_add(l, v, NULL, 0), 0);
	}
	assert_int_equal(gw_baseline_learner_finish(l, &h2), 0);
	gw_baseline_learner_free(l);
	assert_int_equal(gw_baseline_lookup(h2, PL, 850, 48, true, &c, &s), -ERANGE);
	gw_baseline_free(h2);
	h2 = NULL;
	/* the same file as version 4: refused, with the reason and how to learn it again */
	FILE *f = fopen(path, "r");
	char *buf = malloc(1 << 20);
	size_t n;

	assert_non_null(f);
	assert_non_null(buf);
	n = fread(buf, 1, (1 << 20) - 1, f);
	fclose(f);
	buf[n] = 0;
	char *ver = strstr(buf, "\"version\":5");   /* the file is compact JSON */

	assert_non_null(ver);
	ver[strlen("\"version\":")] = '4';
	f = fopen(path, "w");
	assert_non_null(f);
	fputs(buf, f);
	fclose(f);
	free(buf);
	assert_int_equal(gw_baseline_load(path, &gb, &h2, err), -EINVAL);
	assert_non_null(strstr(err, "baseline version 4, this gearwatch reads version 5"));
	assert_non_null(strstr(err, "whether their speed varied"));
	assert_non_null(strstr(err, "learn it again"));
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
		cmocka_unit_test(test_lengths),
		cmocka_unit_test(test_varying),
		cmocka_unit_test(test_signature_file),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
