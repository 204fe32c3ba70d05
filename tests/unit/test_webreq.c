/* The request parser of gearwatch web (common/net/webreq.h): decoding, the path rules that
 * keep a request inside the asset directory, typed parameters with their refusals, the
 * bearer comparison and the listen address. Times are checked against hand-computed epochs. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "net/webreq.h"

static int parse(const char *target, struct gw_webreq *r, struct gw_webreq_err *e)
{
	return gw_webreq_parse(target, strlen(target), r, e);
}

static void test_unescape(void **state)
{
	char out[16];

	(void)state;
	assert_int_equal(gw_webreq_unescape("a%2Fb+c", 7, true, out, sizeof out), 5);
	assert_string_equal(out, "a/b c");
	assert_int_equal(gw_webreq_unescape("a+b", 3, false, out, sizeof out), 3);
	assert_string_equal(out, "a+b");
	assert_int_equal(gw_webreq_unescape("%e2%82%ac", 9, false, out, sizeof out), 3);
	assert_int_equal(gw_webreq_unescape("%4", 2, false, out, sizeof out), -EINVAL);
	assert_int_equal(gw_webreq_unescape("%", 1, false, out, sizeof out), -EINVAL);
	assert_int_equal(gw_webreq_unescape("%zz", 3, false, out, sizeof out), -EINVAL);
	assert_int_equal(gw_webreq_unescape("a%00b", 5, false, out, sizeof out), -EINVAL);
	assert_int_equal(gw_webreq_unescape("a%0Ab", 5, false, out, sizeof out), -EINVAL);
	assert_int_equal(gw_webreq_unescape("a\tb", 3, false, out, sizeof out), -EINVAL);
	assert_int_equal(gw_webreq_unescape("0123456789abcdef", 16, false, out, sizeof out),
			 -E2BIG);
	assert_int_equal(gw_webreq_unescape("0123456789abcde", 15, false, out, sizeof out), 15);
}

static void test_paths(void **state)
{
	static const char *const bad[] = {
		"/..", "/../etc/passwd", "/js/../../x", "/%2e%2e/x", "/%2E%2E", "/a/./b", "/a//b",
		"/a/", "/a%00b", "/a%5cb", "/a\\b", "x", "", "/%2", "?x=1", "//",
	};
	struct gw_webreq r;
	struct gw_webreq_err e;
	char file[128];

	(void)state;
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		if (parse(bad[i], &r, &e) == 0)
			fail_msg("accepted '%s'", bad[i]);
		assert_string_equal(e.param, "");
	}
	assert_int_equal(parse("/", &r, &e), 0);
	assert_int_equal(gw_webreq_asset_path(r.path, file, sizeof file), 0);
	assert_string_equal(file, "index.html");
	assert_int_equal(parse("/js/dygraph.min.js?v=2#top", &r, &e), 0);
	assert_string_equal(r.path, "/js/dygraph.min.js");
	assert_int_equal(gw_webreq_asset_path(r.path, file, sizeof file), 0);
	assert_string_equal(file, "js/dygraph.min.js");
	assert_int_equal(parse("/api/captures/capture-20260101T000000Z-1.wav", &r, &e), 0);
	/* asset names: hidden files, odd characters, too deep */
	assert_int_equal(gw_webreq_asset_path("/.git/config", file, sizeof file), -EINVAL);
	assert_int_equal(gw_webreq_asset_path("/a b", file, sizeof file), -EINVAL);
	assert_int_equal(gw_webreq_asset_path("/a/b/c/d/e/f/g/h/i", file, sizeof file), -EINVAL);
	assert_int_equal(gw_webreq_asset_path("/a/b/c/d/e/f/g/h", file, sizeof file), 0);
	assert_int_equal(gw_webreq_asset_path("/app.js", file, 6), -EINVAL);
	assert_int_equal(gw_webreq_asset_path("/app.js", file, 7), 0);
}

static void test_params(void **state)
{
	static const char *const trend[] = { "feature", "from", "to", "points", NULL };
	struct gw_webreq r;
	struct gw_webreq_err e;
	char name[64];
	uint64_t n;

	(void)state;
	assert_int_equal(parse("/api/trend?feature=ring_a.rms&points=500&&to=now", &r, &e), 0);
	assert_int_equal(r.n, 3);
	assert_string_equal(gw_webreq_get(&r, "feature"), "ring_a.rms");
	assert_null(gw_webreq_get(&r, "from"));
	assert_int_equal(gw_webreq_only(&r, trend, &e), 0);
	assert_int_equal(gw_webreq_uint(&r, "points", 1, 5000, 200, &n, &e), 0);
	assert_int_equal(n, 500);
	assert_int_equal(gw_webreq_uint(&r, "limit", 1, 5000, 200, &n, &e), 0);
	assert_int_equal(n, 200);
	assert_int_equal(gw_webreq_name(&r, "feature", NULL, name, sizeof name, &e), 0);
	assert_string_equal(name, "ring_a.rms");
	assert_int_equal(gw_webreq_name(&r, "machine", "rig1", name, sizeof name, &e), 0);
	assert_string_equal(name, "rig1");
	assert_int_equal(gw_webreq_name(&r, "sensor", NULL, name, sizeof name, &e), -ENOENT);
	assert_string_equal(e.param, "sensor");
	assert_non_null(strstr(e.msg, "required"));

	assert_int_equal(parse("/api/trend?points=0", &r, &e), 0);
	assert_int_equal(gw_webreq_uint(&r, "points", 1, 5000, 200, &n, &e), -EINVAL);
	assert_string_equal(e.param, "points");
	assert_non_null(strstr(e.msg, "expected an integer from 1 to 5000"));
	assert_int_equal(parse("/api/trend?points=-3", &r, &e), 0);
	assert_int_equal(gw_webreq_uint(&r, "points", 1, 5000, 200, &n, &e), -EINVAL);
	assert_int_equal(parse("/api/trend?points=99999999999999999999", &r, &e), 0);
	assert_int_equal(gw_webreq_uint(&r, "points", 1, 5000, 200, &n, &e), -EINVAL);

	assert_int_equal(parse("/api/trend?feature=../x", &r, &e), 0);
	assert_int_equal(gw_webreq_name(&r, "feature", NULL, name, sizeof name, &e), -EINVAL);
	assert_string_equal(e.param, "feature");
	assert_int_equal(parse("/api/trend?feature=a%20b", &r, &e), 0);
	assert_int_equal(gw_webreq_name(&r, "feature", NULL, name, sizeof name, &e), -EINVAL);

	assert_int_equal(parse("/api/trend?colour=red", &r, &e), 0);
	assert_int_equal(gw_webreq_only(&r, trend, &e), -EINVAL);
	assert_string_equal(e.param, "colour");
	assert_string_equal(e.msg, "unknown parameter 'colour'; expected feature, from, to, points");

	assert_int_equal(parse("/api/trend?a=1&a=2", &r, &e), -EINVAL);
	assert_string_equal(e.param, "a");
	assert_int_equal(parse("/api/trend?A=1", &r, &e), -EINVAL);
	assert_int_equal(parse("/api/trend?=1", &r, &e), -EINVAL);
	assert_int_equal(parse("/api/trend?x=%zz", &r, &e), -EINVAL);
	assert_string_equal(e.param, "x");
	assert_int_equal(parse("/api/trend?a=1&b=2&c=3&d=4&e=5&f=6&g=7&h=8&i=9&j=10&k=11&l=12&m=13"
			       "&n=14&o=15&p=16", &r, &e), 0);
	assert_int_equal(parse("/api/trend?a=1&b=2&c=3&d=4&e=5&f=6&g=7&h=8&i=9&j=10&k=11&l=12&m=13"
			       "&n=14&o=15&p=16&q=17", &r, &e), -EINVAL);
	assert_string_equal(e.param, "q");
}

static void test_times(void **state)
{
	const int64_t now = 1780000000000LL;
	struct gw_webreq r;
	struct gw_webreq_err e;
	int64_t t;

	(void)state;
	/* 2026-05-01T12:00:00Z: 20574 days after 1970-01-01, plus 12 h */
	assert_int_equal(parse("/api/x?from=2026-05-01T12:00:00Z&to=2026-05-01T12:00:00.25", &r,
			       &e), 0);
	assert_int_equal(gw_webreq_time(&r, "from", now, 0, &t, &e), 0);
	assert_int_equal(t, (20574LL * 86400 + 12 * 3600) * 1000);
	assert_int_equal(gw_webreq_time(&r, "to", now, 0, &t, &e), 0);
	assert_int_equal(t, (20574LL * 86400 + 12 * 3600) * 1000 + 250);
	/* 2024-02-29 exists (leap), 2023-02-29 does not */
	assert_int_equal(parse("/api/x?a=2024-02-29T00:00Z&b=2023-02-29T00:00Z", &r, &e), 0);
	assert_int_equal(gw_webreq_time(&r, "a", now, 0, &t, &e), 0);
	assert_int_equal(t, 19782LL * 86400000);
	assert_int_equal(gw_webreq_time(&r, "b", now, 0, &t, &e), -EINVAL);
	assert_string_equal(e.param, "b");
	assert_non_null(strstr(e.msg, "expected milliseconds since 1970"));
	assert_int_equal(parse("/api/x?a=now&b=-1h&c=now-7d&d=123&e=-0s&f=1y&g=-h", &r, &e), 0);
	assert_int_equal(gw_webreq_time(&r, "a", now, 0, &t, &e), 0);
	assert_int_equal(t, now);
	assert_int_equal(gw_webreq_time(&r, "b", now, 0, &t, &e), 0);
	assert_int_equal(t, now - 3600000);
	assert_int_equal(gw_webreq_time(&r, "c", now, 0, &t, &e), 0);
	assert_int_equal(t, now - 7 * 86400000LL);
	assert_int_equal(gw_webreq_time(&r, "d", now, 0, &t, &e), 0);
	assert_int_equal(t, 123);
	assert_int_equal(gw_webreq_time(&r, "e", now, 0, &t, &e), 0);
	assert_int_equal(t, now);
	assert_int_equal(gw_webreq_time(&r, "f", now, 0, &t, &e), -EINVAL);
	assert_int_equal(gw_webreq_time(&r, "g", now, 0, &t, &e), -EINVAL);
	assert_int_equal(gw_webreq_time(&r, "absent", now, 42, &t, &e), 0);
	assert_int_equal(t, 42);
	assert_int_equal(parse("/api/x?a=253402300800000&b=9999-12-31T23:59:59.999Z&c=-99999999y",
			       &r, &e), 0);
	assert_int_equal(gw_webreq_time(&r, "a", now, 0, &t, &e), -EINVAL);
	assert_int_equal(gw_webreq_time(&r, "b", now, 0, &t, &e), 0);
	assert_int_equal(t, 253402300799999LL);
	assert_int_equal(gw_webreq_time(&r, "c", now, 0, &t, &e), -EINVAL);
}

static void test_capture_names(void **state)
{
	(void)state;
	assert_true(gw_webreq_capture_name_ok("capture-20261218T043822Z-0.wav"));
	assert_true(gw_webreq_capture_name_ok("capture-20261218T043822Z-17.json"));
	assert_false(gw_webreq_capture_name_ok("capture-20261218T043822Z-0.wav.part"));
	assert_false(gw_webreq_capture_name_ok("capture-20261218T043822Z-.wav"));
	assert_false(gw_webreq_capture_name_ok("capture-2026121xT043822Z-0.wav"));
	assert_false(gw_webreq_capture_name_ok("events.jsonl"));
	assert_false(gw_webreq_capture_name_ok("../capture-20261218T043822Z-0.wav"));
}

static void test_bearer(void **state)
{
	static const char token[] = "s3cret-token-0123456789";
	const size_t n = sizeof token - 1;

	(void)state;
	assert_true(gw_webreq_bearer_ok("Bearer s3cret-token-0123456789", token, n));
	assert_false(gw_webreq_bearer_ok("Bearer s3cret-token-012345678", token, n));
	assert_false(gw_webreq_bearer_ok("Bearer s3cret-token-01234567890", token, n));
	assert_false(gw_webreq_bearer_ok("Bearer x3cret-token-0123456789", token, n));
	assert_false(gw_webreq_bearer_ok("Basic s3cret-token-0123456789", token, n));
	assert_false(gw_webreq_bearer_ok("Bearer ", token, n));
	assert_false(gw_webreq_bearer_ok(NULL, token, n));
	assert_false(gw_webreq_bearer_ok("Bearer ", "", 0));
}

static void test_listen(void **state)
{
	struct gw_webreq_err e;
	char host[64];
	unsigned port;
	bool v6;

	(void)state;
	assert_int_equal(gw_webreq_listen_parse("127.0.0.1:8790", host, sizeof host, &port, &v6, &e),
			 0);
	assert_string_equal(host, "127.0.0.1");
	assert_int_equal(port, 8790);
	assert_false(v6);
	assert_int_equal(gw_webreq_listen_parse("[::1]:8790", host, sizeof host, &port, &v6, &e), 0);
	assert_string_equal(host, "::1");
	assert_true(v6);
	assert_int_equal(gw_webreq_listen_parse(":80", host, sizeof host, &port, &v6, &e), 0);
	assert_string_equal(host, "0.0.0.0");
	assert_int_equal(gw_webreq_listen_parse("localhost:1", host, sizeof host, &port, &v6, &e), 0);
	static const char *const bad[] = { "127.0.0.1", "127.0.0.1:0", "127.0.0.1:65536",
					   "::1:8790", "[::1]8790", "[]:80", "a b:80", "h:8x" };

	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		if (gw_webreq_listen_parse(bad[i], host, sizeof host, &port, &v6, &e) == 0)
			fail_msg("accepted '%s'", bad[i]);
		assert_non_null(strstr(e.msg, "expected HOST:PORT"));
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_unescape),   cmocka_unit_test(test_paths),
		cmocka_unit_test(test_params),     cmocka_unit_test(test_times),
		cmocka_unit_test(test_capture_names), cmocka_unit_test(test_bearer),
		cmocka_unit_test(test_listen),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
