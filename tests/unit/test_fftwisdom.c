/* FFTW wisdom kept in a directory: written when something new was planned and only then, read
 * back into a planner that forgot it (FFTW_WISDOM_ONLY finds the plan afterwards, not before),
 * the plan rebuilt from it computing the same spectrum to the bit, and files that cannot be
 * used refused with their path and why, leaving the planner without wisdom. */
#include <errno.h>
#include <fftw3.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <cmocka.h>

#include "dsp/fftwisdom.h"
#include "gw_test_tmp.h"

#define N 3000 /* 2^3 3 5^3: a plan of several codelets */

static bool have_plan(int n)
{
	double *in = fftw_alloc_real((size_t)n);
	fftw_complex *out = fftw_alloc_complex((size_t)n / 2 + 1);
	fftw_plan p = fftw_plan_dft_r2c_1d(n, in, out, FFTW_ESTIMATE | FFTW_WISDOM_ONLY);

	if (p)
		fftw_destroy_plan(p);
	fftw_free(in);
	fftw_free(out);
	return p != NULL;
}

/* The r2c spectrum of a cosine of 7 cycles plus one of 400 of amplitude 0.25 and phase 1 */
static void spectrum(fftw_complex *out)
{
	double *in = fftw_alloc_real(N);
	fftw_plan p = fftw_plan_dft_r2c_1d(N, in, out, FFTW_ESTIMATE);

	assert_non_null(p);
	for (int i = 0; i < N; i++)
		in[i] = cos(2 * M_PI * 7 * i / N) + 0.25 * cos(2 * M_PI * 400 * i / N + 1);
	fftw_execute(p);
	fftw_destroy_plan(p);
	fftw_free(in);
}

static void write_file(const char *path, const char *text)
{
	FILE *f = fopen(path, "w");

	assert_non_null(f);
	assert_int_equal(fputs(text, f) >= 0, 1);
	assert_int_equal(fclose(f), 0);
}

static char *read_file(const char *path)
{
	FILE *f = fopen(path, "r");
	char *s = calloc(1, 1 << 20);

	assert_non_null(f);
	assert_true(fread(s, 1, (1 << 20) - 1, f) > 0);
	fclose(f);
	return s;
}

static void test_round_trip(void **state)
{
	char dir[PATH_MAX], path[PATH_MAX], msg[GW_ERR_MAX];
	struct gw_fftwisdom *w;
	fftw_complex *a = fftw_alloc_complex(N / 2 + 1), *b = fftw_alloc_complex(N / 2 + 1);

	(void)state;
	fftw_forget_wisdom();
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "wisdom"), 0);
	assert_int_equal(gw_fftwisdom_new(dir, &w), 0);
	gw_test_path(dir, GW_FFTWISDOM_FILE_DOUBLE, path, sizeof path);
	assert_string_equal(gw_fftwisdom_path(w, GW_FFTWISDOM_DOUBLE), path);
	/* no file yet: nothing imported, no warning */
	assert_int_equal(gw_fftwisdom_import(w, GW_FFTWISDOM_DOUBLE, msg), 0);
	assert_string_equal(msg, "");
	assert_false(have_plan(N));
	spectrum(a);
	/* the analytic spectrum: N/2 at bin 7, N/8 e^i at bin 400, nothing elsewhere */
	assert_true(fabs(a[7][0] - N / 2.0) < 1e-9 && fabs(a[7][1]) < 1e-9);
	assert_true(fabs(a[400][0] - N / 8.0 * cos(1.0)) < 1e-9);
	assert_true(fabs(a[400][1] - N / 8.0 * sin(1.0)) < 1e-9);
	assert_true(fabs(a[8][0]) < 1e-9 && fabs(a[8][1]) < 1e-9);

	const int n = gw_fftwisdom_export(w, GW_FFTWISDOM_DOUBLE, msg);

	assert_true(n > 1);
	char *text = read_file(path);

	assert_memory_equal(text, "(fftw-3", 7);
	/* the single-precision planner made no plan: no file for it */
	assert_int_equal(gw_fftwisdom_export(w, GW_FFTWISDOM_SINGLE, msg), 0);
	gw_test_path(dir, GW_FFTWISDOM_FILE_SINGLE, path, sizeof path);
	assert_int_equal(access(path, F_OK), -1);
	/* nothing new since: the file is left alone */
	assert_int_equal(gw_fftwisdom_export(w, GW_FFTWISDOM_DOUBLE, msg), 0);
	gw_fftwisdom_free(w);

	/* a new process: no wisdom until the import, then the plan is in it */
	fftw_forget_wisdom();
	assert_false(have_plan(N));
	assert_int_equal(gw_fftwisdom_new(dir, &w), 0);
	assert_int_equal(gw_fftwisdom_import(w, GW_FFTWISDOM_DOUBLE, msg), n);
	assert_true(have_plan(N));
	spectrum(b);
	assert_memory_equal(a, b, (N / 2 + 1) * sizeof *a);
	/* planning from the wisdom added nothing to write, FFTW's export order aside */
	assert_int_equal(gw_fftwisdom_export(w, GW_FFTWISDOM_DOUBLE, msg), 0);
	/* a new size is */
	assert_false(have_plan(2 * N));
	fftw_complex *c = fftw_alloc_complex(N + 1);
	double *in = fftw_alloc_real(2 * N);
	fftw_plan p = fftw_plan_dft_r2c_1d(2 * N, in, c, FFTW_ESTIMATE);

	assert_true(gw_fftwisdom_export(w, GW_FFTWISDOM_DOUBLE, msg) > n);
	fftw_destroy_plan(p);
	fftw_free(in);
	fftw_free(c);
	gw_fftwisdom_free(w);
	free(text);
	fftw_free(a);
	fftw_free(b);
}

static void refused(const char *dir, const char *content, const char *why)
{
	char path[PATH_MAX], msg[GW_ERR_MAX];
	struct gw_fftwisdom *w;

	gw_test_path(dir, GW_FFTWISDOM_FILE_DOUBLE, path, sizeof path);
	write_file(path, content);
	fftw_forget_wisdom();
	assert_int_equal(gw_fftwisdom_new(dir, &w), 0);
	assert_int_equal(gw_fftwisdom_import(w, GW_FFTWISDOM_DOUBLE, msg), -EINVAL);
	if (!strstr(msg, path) || !strstr(msg, why))
		fail_msg("'%s': not the path and '%s'", msg, why);
	assert_false(have_plan(N));
	/* the next export replaces it with good wisdom */
	fftw_complex *a = fftw_alloc_complex(N / 2 + 1);

	spectrum(a);
	assert_true(gw_fftwisdom_export(w, GW_FFTWISDOM_DOUBLE, msg) > 0);
	fftw_forget_wisdom();
	assert_int_equal(fftw_import_wisdom_from_filename(path), 1);
	assert_true(have_plan(N));
	fftw_free(a);
	gw_fftwisdom_free(w);
}

static void test_refused(void **state)
{
	char dir[PATH_MAX], path[PATH_MAX];
	fftw_complex *a = fftw_alloc_complex(N / 2 + 1);
	char *good, *torn, *header;

	(void)state;
	fftw_forget_wisdom();
	spectrum(a);
	good = fftw_export_wisdom_to_string();
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "wisdom"), 0);
	/* a file cut in the middle of an entry (a crash while writing without the rename) */
	torn = strdup(good);
	torn[strlen(torn) / 2] = '\0';
	refused(dir, torn, "corrupt FFTW wisdom (FFTW cannot parse it)");
	refused(dir, "", "corrupt FFTW wisdom (no \"fftw-3");
	refused(dir, "hello\n", "corrupt FFTW wisdom (no \"fftw-3");
	/* another version: FFTW's header names it */
	header = strdup(good);
	memcpy(header + 1, "fftw-3.3.99", 11);
	refused(dir, header, "FFTW wisdom of \"fftw-3.3.99 fftw_wisdom\", not of this \"fftw-3");
	/* the same version, another set of codelets */
	free(header);
	header = strdup(good);
	memcpy(strstr(header, " #x") + 3, "00000000", 8);
	refused(dir, header, "another build of fftw-3");
	refused(dir, "(fftw-3.3.10 fftwf_wisdom #x1 #x2 #x3 #x4\n)\n", "another FFTW version or "
		"precision");
	/* a directory where the file should be */
	gw_test_path(dir, GW_FFTWISDOM_FILE_SINGLE, path, sizeof path);
	assert_int_equal(mkdir(path, 0700), 0);
	struct gw_fftwisdom *w;
	char msg[GW_ERR_MAX];

	assert_int_equal(gw_fftwisdom_new(dir, &w), 0);
	assert_int_equal(gw_fftwisdom_import(w, GW_FFTWISDOM_SINGLE, msg), -EINVAL);
	assert_non_null(strstr(msg, "not a regular file"));
	/* and the export that cannot replace it says so */
	fftwf_complex *fo = fftwf_alloc_complex(N / 2 + 1);
	float *fi = fftwf_alloc_real(N);
	fftwf_plan fp = fftwf_plan_dft_r2c_1d(N, fi, fo, FFTW_ESTIMATE);

	assert_true(gw_fftwisdom_export(w, GW_FFTWISDOM_SINGLE, msg) < 0);
	if (!strstr(msg, path) || !strstr(msg, "cannot write the FFTW wisdom"))
		fail_msg("'%s'", msg);
	fftwf_destroy_plan(fp);
	fftwf_free(fi);
	fftwf_free(fo);
	gw_fftwisdom_free(w);
	free(header);
	free(torn);
	free(good);
	fftw_free(a);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_round_trip),
		cmocka_unit_test(test_refused),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
