/* libFuzzer target: the CURVE key files, the allowed-clients list and the ZAP decision
 * (common/net/zapauth.h).
 *
 * The first byte picks what the rest is: an allowed-clients list (parsed from memory), a key
 * file (written to /dev/shm with mode 0600, loaded with and without the secret required), or
 * a ZAP request (frames split at 0xff bytes) answered against a list of one known key.
 * Promises checked: a refused input is named in the message; an accepted list holds at least
 * one key; a loaded key pair has a 40-character public key (and its secret when required);
 * a ZAP answer is 200 exactly for the known key over CURVE 1.0, and its request id points
 * at the request's second frame. */
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "net/zapauth.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* the public key of RFC 26's example client */
#define KNOWN_Z85 "Yne@$w-vo<fVvi]a<NY6T1ed:M$fCG*[IaLV{hID"

static char path[64];

static void remove_file(void)
{
	unlink(path);
}

static void fuzz_list(const uint8_t *data, size_t size)
{
	char *text = malloc(size + 1);
	struct gw_zapauth_list *l = NULL;
	char err[GW_ERR_MAX] = "";

	if (!text)
		abort();
	memcpy(text, data, size);
	text[size] = '\0';
	if (gw_zapauth_list_parse(text, "allowed", &l, err) < 0) {
		if (strncmp(err, "allowed", 7) != 0)
			abort();
	} else if (gw_zapauth_list_size(l) < 1) {
		abort();
	}
	gw_zapauth_list_free(l);
	free(text);
}

static void fuzz_keys(const uint8_t *data, size_t size)
{
	struct gw_zapauth_keys k;
	char err[GW_ERR_MAX];
	int fd;

	if (!path[0]) {
		snprintf(path, sizeof path, "/dev/shm/gw-fuzz-zapauth-%ld.key", (long)getpid());
		atexit(remove_file);
	}
	fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
	if (fd < 0 || (size && write(fd, data, size) != (ssize_t)size) || close(fd) < 0)
		abort();
	for (int need_secret = 0; need_secret < 2; need_secret++) {
		err[0] = '\0';
		if (gw_zapauth_load_keys(path, need_secret, &k, err) < 0) {
			if (strncmp(err, path, strlen(path)) != 0)
				abort();
			continue;
		}
		if (strlen(k.public_z85) != GW_KEY_Z85_LEN || (need_secret && !k.has_secret))
			abort();
	}
}

static void fuzz_zap(const struct gw_zapauth_list *known, const uint8_t *data, size_t size)
{
	struct gw_zapauth_frame frames[16];
	struct gw_zapauth_reply rep;
	uint8_t key[GW_KEY_BYTES];
	const char *why;
	size_t n = 0, start = 0, col;

	for (size_t i = 0; i <= size && n < 16; i++)
		if (i == size || data[i] == 0xff) {
			frames[n].data = data + start;
			frames[n].size = i - start;
			n++;
			start = i + 1;
		}
	gw_zapauth_decide(known, frames, n, &rep);
	if (gw_zapauth_z85_decode(KNOWN_Z85, GW_KEY_Z85_LEN, key, &why, &col) < 0)
		abort();
	const int ok = n == 7 && frames[0].size == 3 && !memcmp(frames[0].data, "1.0", 3) &&
		       frames[5].size == 5 && !memcmp(frames[5].data, "CURVE", 5) &&
		       frames[6].size == GW_KEY_BYTES && !memcmp(frames[6].data, key, GW_KEY_BYTES);

	if (ok != (strcmp(rep.status_code, "200") == 0))
		abort();
	if (rep.id && n >= 2 && rep.id != frames[1].data)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct gw_zapauth_list *known;
	char err[GW_ERR_MAX];

	if (!known && gw_zapauth_list_parse(KNOWN_Z85 " rfc26-client\n", "known", &known, err) < 0)
		abort();
	if (size < 1)
		return 0;
	switch (data[0] % 3) {
	case 0:
		fuzz_list(data + 1, size - 1);
		break;
	case 1:
		fuzz_keys(data + 1, size - 1);
		break;
	default:
		fuzz_zap(known, data + 1, size - 1);
		break;
	}
	return 0;
}
