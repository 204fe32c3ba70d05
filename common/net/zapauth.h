/* CURVE keys and the ZAP decision of gearwatchd's publisher: key files, the list of allowed
 * client keys, and the answer to a ZAP 1.0 request (RFC 27), all without sockets.
 *
 * A key is 32 bytes written as 40 characters of Z85 (ZeroMQ's base-85, RFC 32).
 * Files (written by `gearwatch keygen`; '#' starts a comment only as a line's first
 * non-blank character, because '#' is also a Z85 character):
 *
 *   key pair, NAME.key, mode 0600 (the format of czmq's zcert secret files, which load too):
 *     # gearwatch CURVE key pair "rig1-daemon" (gearwatch keygen); keep it secret
 *     public-key = "c?4rGmxGf[=dvK/&Ba4BZ(n)@v*909Np]CoT7H76"
 *     secret-key = "4xvm1G:HzFw2o#Dmr1Oh!2kTrz59Js+[7(5aLfak"
 *   public key, NAME.pub: one line of the allowed-clients format below, so that it can be
 *   appended to that file as it is:
 *     c?4rGmxGf[=dvK/&Ba4BZ(n)@v*909Np]CoT7H76 rig1-daemon
 *   allowed clients ([publish] curve_allowed_clients): one key per line, optionally quoted,
 *   optionally followed by a name for the logs (letters, digits, '_', '-', '.', '@'):
 *     # the plant's historian and the control room
 *     Qw.jH>m^WmkEDNp01Sni@5c^q9gN5otPG9+g:.3* historian
 *     "-nP%Xo@<6ol83#xDG#vu}RY>tx@E9@cFlrKeZrxe" laptop-ana   (quoted: a key may begin with '#')
 *
 * Loaders return 0 or a negative errno with err = "FILE:LINE: what was expected" (or
 * "FILE: ..."); they never print. */
#ifndef GW_ZAPAUTH_H
#define GW_ZAPAUTH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"

#define GW_KEY_BYTES 32
#define GW_KEY_Z85_LEN 40

struct gw_zapauth_keys {
	char public_z85[GW_KEY_Z85_LEN + 1];
	char secret_z85[GW_KEY_Z85_LEN + 1];   /* "" without a secret key */
	uint8_t public_key[GW_KEY_BYTES];
	uint8_t secret_key[GW_KEY_BYTES];
	bool has_secret;
};

/* 40 Z85 characters -> 32 bytes. 0, or -EINVAL with why = what is wrong (static text
 * or a column in col). */
int gw_zapauth_z85_decode(const char *s, size_t len, uint8_t out[GW_KEY_BYTES], const char **why,
			  size_t *col);

/* A key pair (need_secret: the secret key is required; the file must then be a regular file
 * that neither group nor others may read or write, as ssh requires of its keys; a public key
 * written beside it must match it) or a public key (a .pub file, or a .key file whose public
 * half is taken). */
int gw_zapauth_load_keys(const char *path, bool need_secret, struct gw_zapauth_keys *out,
			 char err[GW_ERR_MAX]);

/* A fresh key pair from zmq_curve_keypair; -ENOTSUP when libzmq lacks CURVE. */
int gw_zapauth_generate(struct gw_zapauth_keys *out);

/* The text of the two files for a key pair named name (see the top of this file). */
void gw_zapauth_format_secret(const struct gw_zapauth_keys *k, const char *name, char *out,
			      size_t size);
void gw_zapauth_format_public(const struct gw_zapauth_keys *k, const char *name, char *out,
			      size_t size);

/* The allowed-clients list. */
struct gw_zapauth_list;

/* From a file (refused when group or others may write it: they could add a key) or from a
 * string (name stands for the file in messages). An empty list is refused: it would lock
 * every client out, which is surely not what was meant. */
int gw_zapauth_list_load(const char *path, struct gw_zapauth_list **out, char err[GW_ERR_MAX]);
int gw_zapauth_list_parse(const char *text, const char *name, struct gw_zapauth_list **out,
			  char err[GW_ERR_MAX]);
void gw_zapauth_list_free(struct gw_zapauth_list *l);
size_t gw_zapauth_list_size(const struct gw_zapauth_list *l);
const char *gw_zapauth_list_path(const struct gw_zapauth_list *l);
/* The name given to key (its Z85 when the line names none), or NULL when key is not listed. */
const char *gw_zapauth_list_find(const struct gw_zapauth_list *l, const uint8_t key[GW_KEY_BYTES]);

/* One frame of a ZAP message. */
struct gw_zapauth_frame {
	const void *data;
	size_t size;
};

/* The ZAP domains of the publisher. A CURVE publisher's handshakes go to the handler; a
 * plaintext publisher has a domain too, only so that libzmq refuses ZMTP 1.0 peers (they
 * skip the handshake and would get a pipe, and a subscription to everything, at once: what
 * random bytes instead of a greeting look like). Without a handler in the context its NULL
 * clients get in unasked; with one (left by a CURVE configuration before a reload) they are
 * admitted by gw_zapauth_decide. */
#define GW_ZAP_DOMAIN "gearwatch"
#define GW_ZAP_DOMAIN_PLAINTEXT "gearwatch-plaintext"

/* The answer to a ZAP request: frames [version, request id, domain, address, routing id,
 * mechanism, credentials...]. The reply frames are "1.0", the request id (id/id_size point
 * into the request), status_code, status_text, user_id and an empty metadata frame.
 * A CURVE client whose key l lists gets 200 and its name as user id; any other key, another
 * mechanism or a NULL list gets 400; a malformed request 500. A NULL client in the domain
 * GW_ZAP_DOMAIN_PLAINTEXT gets 200 and plaintext true. */
struct gw_zapauth_reply {
	const void *id;
	size_t id_size;
	const char *status_code;       /* "200", "400", "500" */
	const char *status_text;
	char user_id[GW_KEY_Z85_LEN + 1];
	char key_z85[GW_KEY_Z85_LEN + 1]; /* the client's key, "" when none */
	char address[64];              /* the peer's address as libzmq gives it */
	bool plaintext;                /* a NULL client of a plaintext publisher */
};
void gw_zapauth_decide(const struct gw_zapauth_list *l, const struct gw_zapauth_frame *req,
		       size_t n_frames, struct gw_zapauth_reply *rep);

/* A log limit: at most burst lines per interval_s; gw_zapauth_limit_allow returns whether a
 * line may be written at now_s and, when a new interval opens after suppressed lines, their
 * count in *suppressed (0 otherwise), so that the caller can say how many it left out. */
struct gw_zapauth_limit {
	double interval_s;
	unsigned burst;
	double window_start_s;
	unsigned in_window;
	uint64_t suppressed;
};
bool gw_zapauth_limit_allow(struct gw_zapauth_limit *rl, double now_s, uint64_t *suppressed);

#endif
