/* libFuzzer target: the request parser of gearwatch web (common/net/webreq.h), which sees
 * every request target a browser or a stranger on the network sends before anything is
 * looked up or opened.
 *
 * The input is one request target as it arrives on the request line ("/api/trend?...").
 * Checks: an accepted target has a path that starts with '/' and holds no NUL, control
 * character, backslash, empty, "." or ".." segment after decoding; at most
 * GW_WEBREQ_PARAMS_MAX parameters, each named by [a-z0-9_], none twice, values without
 * control characters; an asset path derived from it has no ".." and no segment starting with
 * '.'; the typed getters never accept what their contract refuses (times within year 9999,
 * integers within their range, names of the allowed characters); a refusal fills its
 * message. The input is also tried as an Authorization header and as a listen address. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "net/webreq.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check_param_text(const char *s)
{
	for (const unsigned char *c = (const unsigned char *)s; *c; c++)
		if (*c < 0x20 || *c == 0x7f)
			abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const char *const names[] = { "feature", "from", "to", "points", NULL };
	struct gw_webreq r;
	struct gw_webreq_err e;
	char file[GW_WEBREQ_PATH_MAX], name[64], host[64];
	char *text = malloc(size + 1);
	unsigned port;
	uint64_t n;
	int64_t t;
	bool v6;

	if (!text)
		return 0;
	memcpy(text, data, size);
	text[size] = '\0';
	if (gw_webreq_parse((const char *)data, size, &r, &e) == 0) {
		if (r.path[0] != '/' || strchr(r.path, '\\') || strstr(r.path, "/../") ||
		    strstr(r.path, "/./") || strstr(r.path, "//"))
			abort();
		check_param_text(r.path);
		if (r.n > GW_WEBREQ_PARAMS_MAX)
			abort();
		for (size_t i = 0; i < r.n; i++) {
			if (!r.p[i].name[0] || strspn(r.p[i].name, "abcdefghijklmnopqrstuvwxyz0123456789_") !=
						      strlen(r.p[i].name))
				abort();
			for (size_t j = 0; j < i; j++)
				if (strcmp(r.p[i].name, r.p[j].name) == 0)
					abort();
			check_param_text(r.p[i].value);
		}
		if (gw_webreq_asset_path(r.path, file, sizeof file) == 0 &&
		    (file[0] == '.' || file[0] == '/' || strstr(file, "/.")))
			abort();
		if (gw_webreq_only(&r, names, &e) < 0 && !e.msg[0])
			abort();
		if (gw_webreq_time(&r, "from", 1780000000000LL, 0, &t, &e) == 0) {
			if (t < 0 || t > 253402300799999LL)
				abort();
		} else if (!e.msg[0] || strcmp(e.param, "from")) {
			abort();
		}
		if (gw_webreq_uint(&r, "points", 1, 5000, 200, &n, &e) == 0 && (n < 1 || n > 5000))
			abort();
		if (gw_webreq_name(&r, "feature", "x", name, sizeof name, &e) == 0 &&
		    !gw_webreq_name_ok(name, sizeof name - 1))
			abort();
	} else if (!e.msg[0]) {
		abort();
	}
	if (gw_webreq_bearer_ok(text, "token", 5) && strcmp(text, "Bearer token") != 0)
		abort();
	if (gw_webreq_listen_parse(text, host, sizeof host, &port, &v6, &e) == 0 &&
	    (port < 1 || port > 65535 || !host[0]))
		abort();
	if (gw_webreq_capture_name_ok(text) && (strchr(text, '/') || strstr(text, "..")))
		abort();
	free(text);
	return 0;
}
