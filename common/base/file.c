#include "file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int gw_file_readable(const char *path)
{
	struct stat st;
	/* O_NONBLOCK: a FIFO must not hang the question */
	const int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
	bool dir;

	if (fd < 0)
		return -errno;
	dir = fstat(fd, &st) == 0 && S_ISDIR(st.st_mode);
	close(fd);
	return dir ? -EISDIR : 0;
}

const char *gw_file_error(int e)
{
	switch (-e) {
	case ENOENT:
		return "no such file";
	case EACCES:
	case EPERM:
		return "permission denied";
	case EISDIR:
		return "is a directory";
	case ENOTDIR:
		return "a part of the path is not a directory";
	default:
		return strerror(-e);
	}
}
