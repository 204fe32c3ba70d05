#include "privdrop.h"

#include <errno.h>
#include <grp.h>
#include <pwd.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* getpwnam_r with a buffer on the stack: entries are short, and NSS may not be reachable
 * later (the result is kept in *pw, its strings in buf). */
static int lookup(const char *user, struct passwd *pw, char *buf, size_t len, char err[GW_ERR_MAX])
{
	struct passwd *found = NULL;
	int r = getpwnam_r(user, pw, buf, len, &found);

	if (r != 0) {
		snprintf(err, GW_ERR_MAX, "[daemon] user: cannot look up '%s': %s", user,
			 strerror(r));
		return -r;
	}
	if (!found) {
		snprintf(err, GW_ERR_MAX, "[daemon] user: no such user '%s'", user);
		return -ENOENT;
	}
	return 0;
}

int gw_privdrop_check(const char *user, char err[GW_ERR_MAX])
{
	struct passwd pw;
	char buf[4096];

	return user[0] ? lookup(user, &pw, buf, sizeof buf, err) : 0;
}

int gw_privdrop_apply(const char *user, const char *state_dir, char err[GW_ERR_MAX])
{
	struct passwd pw;
	char buf[4096];
	int r;

	if (!user[0])
		return 0;
	r = lookup(user, &pw, buf, sizeof buf, err);
	if (r < 0)
		return r;
	if (geteuid() != 0) {
		if (pw.pw_uid == geteuid())
			return 0;
		snprintf(err, GW_ERR_MAX,
			 "[daemon] user: cannot become '%s' (uid %u) without root: running as uid %u",
			 user, (unsigned)pw.pw_uid, (unsigned)geteuid());
		return -EPERM;
	}
	if (pw.pw_uid == 0) {
		snprintf(err, GW_ERR_MAX, "[daemon] user: '%s' is root; name an unprivileged user",
			 user);
		return -EINVAL;
	}
	if (mkdir(state_dir, 0750) < 0 && errno != EEXIST) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "[state] directory: cannot create %.400s: %s", state_dir,
			 strerror(errno));
		return r;
	}
	if (chown(state_dir, pw.pw_uid, pw.pw_gid) < 0) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "[state] directory: cannot give %.400s to '%s': %s",
			 state_dir, user, strerror(errno));
		return r;
	}
	/* groups first: after setuid there is no right left to change them */
	if (initgroups(pw.pw_name, pw.pw_gid) < 0 || setgid(pw.pw_gid) < 0 ||
	    setuid(pw.pw_uid) < 0) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "[daemon] user: cannot become '%s': %s", user,
			 strerror(errno));
		return r;
	}
	if (setuid(0) == 0 || geteuid() == 0) {
		snprintf(err, GW_ERR_MAX, "[daemon] user: root could be regained after becoming '%s'",
			 user);
		return -EPERM;
	}
	return 0;
}
