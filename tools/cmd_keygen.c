/* gearwatch keygen: a CURVE key pair for gearwatchd or one of its clients (common/net/zapauth.h
 * describes the two files). */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "net/zapauth.h"

#define WHO "gearwatch keygen"

static const char usage_text[] =
	"usage: gearwatch keygen [--name NAME] [--force] BASE\n\n"
	"Write a new CURVE key pair: BASE.key (public and secret key, mode 0600: keep it\n"
	"secret) and BASE.pub (the public key, one line \"KEY NAME\").\n"
	"For the daemon: [publish] curve_secret_key_file = BASE.key, and give BASE.pub to the\n"
	"clients (gearwatch subscribe --server-key BASE.pub).\n"
	"For a client: append the line of BASE.pub to the daemon's curve_allowed_clients file,\n"
	"send it SIGHUP, and connect with --client-key BASE.key.\n\n"
	"  -n, --name NAME  the name the daemon's log gives this key (default: BASE's file name)\n"
	"  -f, --force      replace existing files (default: refuse to overwrite a key)\n"
	"  -h, --help       this text\n";

static bool valid_name(const char *s)
{
	size_t n = strlen(s);

	if (n < 1 || n > GW_KEY_Z85_LEN)
		return false;
	for (size_t i = 0; i < n; i++)
		if (!((s[i] >= 'a' && s[i] <= 'z') || (s[i] >= 'A' && s[i] <= 'Z') ||
		      (s[i] >= '0' && s[i] <= '9') || strchr("_-.@", s[i])))
			return false;
	return true;
}

static int write_file(const char *path, const char *text, mode_t mode, bool force)
{
	int fd, r = 0;
	size_t len = strlen(text);

	if (force && unlink(path) < 0 && errno != ENOENT) {
		fprintf(stderr, WHO ": %s: cannot replace: %s\n", path, strerror(errno));
		return -1;
	}
	/* O_EXCL: a key is never overwritten by accident, nor written through a planted link */
	fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, mode);
	if (fd < 0) {
		fprintf(stderr, WHO ": %s: %s%s\n", path, strerror(errno),
			errno == EEXIST ? " (--force replaces it)" : "");
		return -1;
	}
	if (fchmod(fd, mode) < 0 || write(fd, text, len) != (ssize_t)len || fsync(fd) < 0) {
		fprintf(stderr, WHO ": %s: cannot write: %s\n", path, strerror(errno));
		r = -1;
	}
	if (close(fd) < 0 && r == 0) {
		fprintf(stderr, WHO ": %s: cannot write: %s\n", path, strerror(errno));
		r = -1;
	}
	if (r < 0)
		unlink(path);
	return r;
}

int gw_cmd_keygen(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "name", required_argument, NULL, 'n' },
		{ "force", no_argument, NULL, 'f' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	const char *name = NULL, *base;
	bool force = false;
	char key_path[4096], pub_path[4096], text[1024];
	struct gw_zapauth_keys k;
	int c, r;

	while ((c = gw_cli_getopt(argc, argv, "n:fh", opts)) != -1) {
		switch (c) {
		case 'n':
			name = optarg;
			break;
		case 'f':
			force = true;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (optind + 1 != argc)
		return gw_cli_usage_error(optind < argc ? "one BASE expected" : "BASE missing");
	base = argv[optind];
	if (!name) {
		name = strrchr(base, '/') ? strrchr(base, '/') + 1 : base;
	}
	if (!valid_name(name))
		return gw_cli_usage_error("name '%s': 1-%d letters, digits, '_', '-', '.' or '@' "
					  "expected (--name)", name, GW_KEY_Z85_LEN);
	if (snprintf(key_path, sizeof key_path, "%s.key", base) >= (int)sizeof key_path ||
	    snprintf(pub_path, sizeof pub_path, "%s.pub", base) >= (int)sizeof pub_path)
		return gw_cli_usage_error("BASE is too long");
	r = gw_zapauth_generate(&k);
	if (r < 0) {
		fprintf(stderr, WHO ": %s\n", r == -ENOTSUP ? "this libzmq was built without CURVE "
			"security (zmq_has(\"curve\") is false)" : strerror(-r));
		return GW_EXIT_FAILURE;
	}
	gw_zapauth_format_secret(&k, name, text, sizeof text);
	r = write_file(key_path, text, 0600, force);
	memset(text, 0, sizeof text);
	memset(&k.secret_key, 0, sizeof k.secret_key);
	memset(&k.secret_z85, 0, sizeof k.secret_z85);
	if (r < 0)
		return GW_EXIT_FAILURE;
	gw_zapauth_format_public(&k, name, text, sizeof text);
	if (write_file(pub_path, text, 0644, force) < 0) {
		unlink(key_path);
		return GW_EXIT_FAILURE;
	}
	printf("%s: key pair \"%s\" (secret, mode 0600)\n%s: %s %s\n", key_path, name, pub_path,
	       k.public_z85, name);
	return GW_EXIT_OK;
}
