#include "zapauth.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zmq.h>

#define LIST_MAX_BYTES (1u << 20) /* 20 000 keys: far more than a plant has clients */
#define LINE_MAX_CHARS 512

static const char z85_chars[] =
	"0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ.-:+=^!/*?&<>()[]{}@%$#";

int gw_zapauth_z85_decode(const char *s, size_t len, uint8_t out[GW_KEY_BYTES], const char **why,
			  size_t *col)
{
	char buf[GW_KEY_Z85_LEN + 1];

	*col = 0;
	if (len != GW_KEY_Z85_LEN) {
		*why = "a key is 40 Z85 characters";
		return -EINVAL;
	}
	for (size_t i = 0; i < len; i++) {
		if (!s[i] || !strchr(z85_chars, s[i])) {
			*col = i + 1;
			*why = "not a Z85 character";
			return -EINVAL;
		}
	}
	memcpy(buf, s, len);
	buf[len] = '\0';
	/* every 5 characters stand for 4 bytes, and some combinations overflow 32 bits */
	if (!zmq_z85_decode(out, buf)) {
		*why = "not a Z85 encoding of 32 bytes (a group of 5 characters overflows)";
		return -EINVAL;
	}
	return 0;
}

/* Refuse a file whose mode has any of the forbidden bits. */
static int check_mode(const char *path, const char *what, mode_t mode, mode_t forbidden,
		      char err[GW_ERR_MAX])
{
	if (!(mode & forbidden))
		return 0;
	snprintf(err, GW_ERR_MAX, "%s: %s is %s by group or others (mode %04o); run chmod %s %s",
		 path, what, (forbidden & 044) ? "readable or writable" : "writable",
		 (unsigned)(mode & 07777), (forbidden & 044) ? "600" : "go-w", path);
	return -EPERM;
}

/* Read a whole regular file of at most LIST_MAX_BYTES; its mode in *mode. Returns the text
 * (NUL-terminated) or NULL with err set. */
static char *read_file(const char *path, const char *what, mode_t *mode, int *res,
		       char err[GW_ERR_MAX])
{
	int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY);
	struct stat st;
	char *text = NULL;
	size_t n = 0;

	if (fd < 0) {
		*res = -errno;
		snprintf(err, GW_ERR_MAX, "%s: cannot open %s: %s", path, what, strerror(errno));
		return NULL;
	}
	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode)) {
		*res = -EINVAL;
		snprintf(err, GW_ERR_MAX, "%s: %s: not a regular file", path, what);
		goto out;
	}
	*mode = st.st_mode;
	if (st.st_size > (off_t)LIST_MAX_BYTES) {
		*res = -EFBIG;
		snprintf(err, GW_ERR_MAX, "%s: %s is larger than %u bytes", path, what, LIST_MAX_BYTES);
		goto out;
	}
	text = malloc((size_t)st.st_size + 1);
	if (!text) {
		*res = -ENOMEM;
		snprintf(err, GW_ERR_MAX, "%s: out of memory", path);
		goto out;
	}
	while (n < (size_t)st.st_size) {
		ssize_t r = read(fd, text + n, (size_t)st.st_size - n);

		if (r < 0 && errno == EINTR)
			continue;
		if (r <= 0)
			break;
		n += (size_t)r;
	}
	text[n] = '\0';
	if (strlen(text) != n) {
		*res = -EINVAL;
		snprintf(err, GW_ERR_MAX, "%s: %s: NUL byte (a text file was expected)", path, what);
		free(text);
		text = NULL;
	}
out:
	close(fd);
	return text;
}

/* --- line splitting -------------------------------------------------------------------- */

struct lines {
	const char *p;
	int line;
	char buf[LINE_MAX_CHARS + 2];
};

/* The next line without its newline and leading / trailing blanks; NULL at the end, or with
 * *too_long when it does not fit. */
static const char *next_line(struct lines *ls, bool *too_long)
{
	size_t n;
	const char *nl;

	*too_long = false;
	if (!*ls->p)
		return NULL;
	nl = strchr(ls->p, '\n');
	n = nl ? (size_t)(nl - ls->p) : strlen(ls->p);
	ls->line++;
	if (n > LINE_MAX_CHARS) {
		*too_long = true;
		n = LINE_MAX_CHARS;
	}
	memcpy(ls->buf, ls->p, n);
	ls->buf[n] = '\0';
	ls->p = nl ? nl + 1 : ls->p + strlen(ls->p);
	while (n && isspace((unsigned char)ls->buf[n - 1]))
		ls->buf[--n] = '\0';
	return ls->buf + strspn(ls->buf, " \t");
}

/* A key token at *s: "..." or 40 characters up to a blank. Advances *s past it. */
static int take_key(const char **s, const char *name, int line, uint8_t key[GW_KEY_BYTES],
		    char z85[GW_KEY_Z85_LEN + 1], char err[GW_ERR_MAX])
{
	const char *start = *s, *end, *why;
	size_t col;

	if (*start == '"') {
		start++;
		end = strchr(start, '"');
		if (!end) {
			snprintf(err, GW_ERR_MAX, "%s:%d: the key's closing '\"' is missing", name, line);
			return -EINVAL;
		}
		*s = end + 1;
	} else {
		end = start + strcspn(start, " \t");
		*s = end;
	}
	if (gw_zapauth_z85_decode(start, (size_t)(end - start), key, &why, &col) < 0) {
		if (col)
			snprintf(err, GW_ERR_MAX, "%s:%d: key column %zu: '%c' is %s", name, line, col,
				 start[col - 1], why);
		else
			snprintf(err, GW_ERR_MAX, "%s:%d: '%.*s' has %zu characters: %s", name, line,
				 (int)(end - start > 60 ? 60 : end - start), start,
				 (size_t)(end - start), why);
		return -EINVAL;
	}
	memcpy(z85, start, GW_KEY_Z85_LEN);
	z85[GW_KEY_Z85_LEN] = '\0';
	return 0;
}

/* --- key files ------------------------------------------------------------------------- */

static int parse_keys(const char *text, const char *path, bool need_secret,
		      struct gw_zapauth_keys *k, char err[GW_ERR_MAX])
{
	struct lines ls = { .p = text };
	const char *s;
	bool too_long, in_metadata = false, has_public = false;
	int public_line = 0;

	memset(k, 0, sizeof *k);
	while ((s = next_line(&ls, &too_long))) {
		if (too_long) {
			snprintf(err, GW_ERR_MAX, "%s:%d: line longer than %d characters", path, ls.line,
				 LINE_MAX_CHARS);
			return -EINVAL;
		}
		if (!*s || *s == '#')
			continue;
		/* czmq's zcert layout: "metadata" and "curve" headers, name = "value" under them */
		if (!strcmp(s, "metadata") || !strcmp(s, "curve")) {
			in_metadata = !strcmp(s, "metadata");
			continue;
		}
		const char *eq = strchr(s, '=');
		size_t klen = strcspn(s, " \t=");

		if (eq && (klen == 10 && (!strncmp(s, "public-key", 10) || !strncmp(s, "secret-key", 10)))) {
			const bool secret = s[0] == 's';
			const char *v = eq + 1;

			v += strspn(v, " \t");
			if (take_key(&v, path, ls.line, secret ? k->secret_key : k->public_key,
				     secret ? k->secret_z85 : k->public_z85, err) < 0)
				return -EINVAL;
			v += strspn(v, " \t");
			if (*v) {
				snprintf(err, GW_ERR_MAX, "%s:%d: unexpected '%s' after the key", path,
					 ls.line, v);
				return -EINVAL;
			}
			if (secret) {
				k->has_secret = true;
			} else {
				has_public = true;
				public_line = ls.line;
			}
			in_metadata = false;
			continue;
		}
		if (in_metadata)
			continue;
		/* no '=' test: '=' is a Z85 character */
		if (!has_public) {
			/* a .pub file: KEY [NAME] */
			if (take_key(&s, path, ls.line, k->public_key, k->public_z85, err) < 0)
				return -EINVAL;
			has_public = true;
			public_line = ls.line;
			continue;
		}
		snprintf(err, GW_ERR_MAX, "%s:%d: expected public-key = \"KEY\", secret-key = \"KEY\", "
			 "a public key line (KEY NAME) or a # comment", path, ls.line);
		return -EINVAL;
	}
	if (need_secret && !k->has_secret) {
		snprintf(err, GW_ERR_MAX, "%s: no secret-key = \"...\" line (a key pair written by "
			 "`gearwatch keygen`, NAME.key, was expected, not the .pub file)", path);
		return -EINVAL;
	}
	if (k->has_secret) {
		uint8_t derived[GW_KEY_BYTES];
		char z85[GW_KEY_Z85_LEN + 1];

		if (zmq_curve_public(z85, k->secret_z85) < 0 || !zmq_z85_decode(derived, z85)) {
			snprintf(err, GW_ERR_MAX, "%s: cannot derive the public key: %s", path,
				 zmq_strerror(errno));
			return -ENOTSUP;
		}
		if (has_public && memcmp(derived, k->public_key, GW_KEY_BYTES) != 0) {
			snprintf(err, GW_ERR_MAX, "%s:%d: public-key is not the public half of the "
				 "secret-key (the file was edited or mixed from two pairs)", path,
				 public_line);
			return -EINVAL;
		}
		memcpy(k->public_key, derived, GW_KEY_BYTES);
		memcpy(k->public_z85, z85, sizeof z85);
	} else if (!has_public) {
		snprintf(err, GW_ERR_MAX, "%s: no key in the file", path);
		return -EINVAL;
	}
	return 0;
}

int gw_zapauth_load_keys(const char *path, bool need_secret, struct gw_zapauth_keys *out,
			 char err[GW_ERR_MAX])
{
	const char *what = need_secret ? "secret key file" : "public key file";
	mode_t mode = 0;
	int r = 0;
	char *text = read_file(path, what, &mode, &r, err);

	if (!text)
		return r;
	r = parse_keys(text, path, need_secret, out, err);
	memset(text, 0, strlen(text)); /* the secret key does not stay in freed memory */
	free(text);
	/* the mode after the content, so that a .pub file given for a .key is named as such */
	if (r == 0 && need_secret)
		r = check_mode(path, what, mode, 077, err);
	if (r < 0)
		memset(out, 0, sizeof *out);
	return r;
}

int gw_zapauth_generate(struct gw_zapauth_keys *out)
{
	memset(out, 0, sizeof *out);
	if (!zmq_has("curve"))
		return -ENOTSUP;
	/* a public key beginning with '#' would read as a comment in a .pub or allowed-clients
	 * line unquoted: draw again (1 in 85) */
	do {
		if (zmq_curve_keypair(out->public_z85, out->secret_z85) < 0)
			return -errno;
	} while (out->public_z85[0] == '#');
	if (!zmq_z85_decode(out->public_key, out->public_z85) ||
	    !zmq_z85_decode(out->secret_key, out->secret_z85))
		return -EINVAL;
	out->has_secret = true;
	return 0;
}

void gw_zapauth_format_secret(const struct gw_zapauth_keys *k, const char *name, char *out,
			      size_t size)
{
	snprintf(out, size,
		 "# gearwatch CURVE key pair \"%s\" (written by gearwatch keygen).\n"
		 "# Keep this file secret: mode 0600, readable only by its user.\n"
		 "public-key = \"%s\"\n"
		 "secret-key = \"%s\"\n", name, k->public_z85, k->secret_z85);
}

void gw_zapauth_format_public(const struct gw_zapauth_keys *k, const char *name, char *out,
			      size_t size)
{
	snprintf(out, size,
		 "# gearwatch CURVE public key \"%s\" (written by gearwatch keygen).\n"
		 "# A client's: append the key line to the daemon's [publish] curve_allowed_clients.\n"
		 "# The daemon's: give this file to clients (gearwatch subscribe --server-key).\n"
		 "%s %s\n", name, k->public_z85, name);
}

/* --- the allowed list ------------------------------------------------------------------ */

struct entry {
	uint8_t key[GW_KEY_BYTES];
	char name[GW_KEY_Z85_LEN + 1];
	int line;
};

struct gw_zapauth_list {
	struct entry *e;
	size_t n;
	char path[4096];
};

static bool name_char(char c)
{
	return isalnum((unsigned char)c) || c == '_' || c == '-' || c == '.' || c == '@';
}

int gw_zapauth_list_parse(const char *text, const char *name, struct gw_zapauth_list **out,
			  char err[GW_ERR_MAX])
{
	struct gw_zapauth_list *l = calloc(1, sizeof *l);
	struct lines ls = { .p = text };
	const char *s;
	bool too_long;
	size_t cap = 0;
	int r = -EINVAL;

	if (!l)
		return -ENOMEM;
	snprintf(l->path, sizeof l->path, "%s", name);
	while ((s = next_line(&ls, &too_long))) {
		struct entry e = { .line = ls.line };
		char z85[GW_KEY_Z85_LEN + 1];

		if (too_long) {
			snprintf(err, GW_ERR_MAX, "%s:%d: line longer than %d characters", name, ls.line,
				 LINE_MAX_CHARS);
			goto fail;
		}
		if (!*s || *s == '#')
			continue;
		if (take_key(&s, name, ls.line, e.key, z85, err) < 0)
			goto fail;
		s += strspn(s, " \t");
		size_t nlen = strcspn(s, " \t");

		if (nlen && *s != '#') {
			for (size_t i = 0; i < nlen; i++)
				if (!name_char(s[i]) || nlen > GW_KEY_Z85_LEN) {
					snprintf(err, GW_ERR_MAX, "%s:%d: name '%.*s': 1-%d letters, "
						 "digits, '_', '-', '.' or '@' expected", name,
						 ls.line, (int)(nlen > 60 ? 60 : nlen), s,
						 GW_KEY_Z85_LEN);
					goto fail;
				}
			memcpy(e.name, s, nlen);
			s += nlen;
			s += strspn(s, " \t");
		} else {
			memcpy(e.name, z85, sizeof z85);
		}
		if (*s && *s != '#') {
			snprintf(err, GW_ERR_MAX, "%s:%d: unexpected '%s' (expected KEY [NAME] "
				 "[# comment])", name, ls.line, s);
			goto fail;
		}
		for (size_t i = 0; i < l->n; i++)
			if (!memcmp(l->e[i].key, e.key, GW_KEY_BYTES)) {
				snprintf(err, GW_ERR_MAX, "%s:%d: duplicate key (first at line %d)",
					 name, ls.line, l->e[i].line);
				goto fail;
			}
		if (l->n == cap) {
			size_t ncap = cap ? cap * 2 : 16;
			struct entry *ne = realloc(l->e, ncap * sizeof *ne);

			if (!ne) {
				r = -ENOMEM;
				snprintf(err, GW_ERR_MAX, "%s: out of memory", name);
				goto fail;
			}
			l->e = ne;
			cap = ncap;
		}
		l->e[l->n++] = e;
	}
	if (l->n == 0) {
		snprintf(err, GW_ERR_MAX, "%s: no client key in the file: every client would be "
			 "refused (add the lines of the clients' .pub files)", name);
		goto fail;
	}
	*out = l;
	return 0;
fail:
	gw_zapauth_list_free(l);
	return r;
}

int gw_zapauth_list_load(const char *path, struct gw_zapauth_list **out, char err[GW_ERR_MAX])
{
	mode_t mode = 0;
	int r = 0;
	char *text = read_file(path, "allowed-clients file", &mode, &r, err);

	if (!text)
		return r;
	r = check_mode(path, "allowed-clients file", mode, 022, err);
	if (r == 0)
		r = gw_zapauth_list_parse(text, path, out, err);
	free(text);
	return r;
}

void gw_zapauth_list_free(struct gw_zapauth_list *l)
{
	if (!l)
		return;
	free(l->e);
	free(l);
}

size_t gw_zapauth_list_size(const struct gw_zapauth_list *l)
{
	return l ? l->n : 0;
}

const char *gw_zapauth_list_path(const struct gw_zapauth_list *l)
{
	return l ? l->path : "";
}

const char *gw_zapauth_list_find(const struct gw_zapauth_list *l, const uint8_t key[GW_KEY_BYTES])
{
	for (size_t i = 0; l && i < l->n; i++)
		if (!memcmp(l->e[i].key, key, GW_KEY_BYTES))
			return l->e[i].name;
	return NULL;
}

/* --- ZAP ------------------------------------------------------------------------------- */

static bool frame_is(const struct gw_zapauth_frame *f, const char *s)
{
	return f->size == strlen(s) && !memcmp(f->data, s, f->size);
}

void gw_zapauth_decide(const struct gw_zapauth_list *l, const struct gw_zapauth_frame *req,
		       size_t n_frames, struct gw_zapauth_reply *rep)
{
	memset(rep, 0, sizeof *rep);
	rep->status_code = "500";
	rep->status_text = "malformed ZAP request";
	if (n_frames < 6 || !frame_is(&req[0], "1.0")) {
		if (n_frames >= 2) {
			rep->id = req[1].data;
			rep->id_size = req[1].size;
		}
		return;
	}
	rep->id = req[1].data;
	rep->id_size = req[1].size;
	snprintf(rep->address, sizeof rep->address, "%.*s",
		 (int)(req[3].size < sizeof rep->address ? req[3].size : sizeof rep->address - 1),
		 (const char *)req[3].data);
	rep->status_code = "400";
	if (frame_is(&req[2], GW_ZAP_DOMAIN_PLAINTEXT) && frame_is(&req[5], "NULL")) {
		rep->status_code = "200";
		rep->status_text = "OK";
		rep->plaintext = true;
		return;
	}
	if (!frame_is(&req[5], "CURVE")) {
		rep->status_text = "CURVE required";
		return;
	}
	if (n_frames != 7 || req[6].size != GW_KEY_BYTES) {
		rep->status_code = "500";
		return;
	}
	if (!zmq_z85_encode(rep->key_z85, req[6].data, GW_KEY_BYTES))
		rep->key_z85[0] = '\0';
	const char *name = gw_zapauth_list_find(l, req[6].data);

	if (!name) {
		rep->status_text = "unknown client key";
		return;
	}
	rep->status_code = "200";
	rep->status_text = "OK";
	snprintf(rep->user_id, sizeof rep->user_id, "%s", name);
}

bool gw_zapauth_limit_allow(struct gw_zapauth_limit *rl, double now_s, uint64_t *suppressed)
{
	*suppressed = 0;
	if (rl->in_window == 0 || now_s - rl->window_start_s >= rl->interval_s ||
	    now_s < rl->window_start_s) {
		*suppressed = rl->suppressed;
		rl->suppressed = 0;
		rl->window_start_s = now_s;
		rl->in_window = 0;
	}
	if (rl->in_window < rl->burst) {
		rl->in_window++;
		return true;
	}
	rl->suppressed++;
	return false;
}
