/* The JSON files of signatures and baselines: written whole or not at all (a temporary
 * renamed over the old file, which a failed write leaves as it was), the gearbox stamp
 * checked against another gearbox, number arrays with nulls for NaN. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cmocka.h>

#include "conf/config.h"
#include "gw_test_tmp.h"
#include "io/gbjson.h"

static char *slurp(const char *path)
{
	FILE *f = fopen(path, "re");
	static char buf[4096];
	size_t n;

	if (!f)
		return NULL;
	n = fread(buf, 1, sizeof buf - 1, f);
	buf[n] = '\0';
	fclose(f);
	return buf;
}

static void test_write_replaces_whole_or_not_at_all(void **state)
{
	char dir[PATH_MAX], path[PATH_MAX], tmp[PATH_MAX + 8], err[GW_ERR_MAX] = "";
	json_t *a = json_pack("{s:i}", "version", 1), *b = json_pack("{s:i}", "version", 2);

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "gbjson"), 0);
	gw_test_path(dir, "x.json", path, sizeof path);
	snprintf(tmp, sizeof tmp, "%s.tmp", path);
	assert_int_equal(gw_gbjson_write(a, path, "baseline", err), 0);
	assert_string_equal(slurp(path), "{\"version\":1}");
	assert_int_equal(access(tmp, F_OK), -1);               /* renamed, not left */
	assert_int_equal(gw_gbjson_write(b, path, "baseline", err), 0);
	assert_string_equal(slurp(path), "{\"version\":2}");

	/* the temporary cannot be made (a directory holds its name): the old file stays */
	assert_int_equal(mkdir(tmp, 0700), 0);
	assert_int_equal(gw_gbjson_write(a, path, "baseline", err), -EIO);
	assert_non_null(strstr(err, "x.json: cannot write the baseline: "));
	assert_string_equal(slurp(path), "{\"version\":2}");
	json_decref(a);
	json_decref(b);
}

static void test_gearbox_stamp(void **state)
{
	struct gw_gearbox g, other;
	char err[GW_ERR_MAX] = "";
	json_t *root = json_object();

	(void)state;
	gw_gearbox_default(&g);
	other = g;
	other.zp = g.zp + 1;
	json_object_set_new(root, "gearbox", gw_gbjson_new(&g));
	assert_int_equal(gw_gbjson_check(root, &g, "s.json", "signatures", err), 0);
	assert_true(gw_gbjson_check(root, &other, "s.json", "signatures", err) < 0);
	assert_non_null(strstr(err, "s.json"));
	json_decref(root);
}

static void test_numbers_with_nan(void **state)
{
	const double v[3] = { 1.5, NAN, -2 };
	double out[3];
	json_t *a = gw_gbjson_numbers_new(v, 3);

	(void)state;
	assert_true(json_is_null(json_array_get(a, 1)));
	assert_int_equal(gw_gbjson_numbers_read(a, 3, out), 0);
	assert_true(out[0] == 1.5 && isnan(out[1]) && out[2] == -2);
	assert_int_equal(gw_gbjson_numbers_read(a, 2, out), -EINVAL);   /* exactly n */
	json_decref(a);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_write_replaces_whole_or_not_at_all),
		cmocka_unit_test(test_gearbox_stamp),
		cmocka_unit_test(test_numbers_with_nan),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
