/* A fault injector for whole-program tests, loaded with LD_PRELOAD: it fails the k-th call of
 * one kind of file operation on the files whose path contains a given text, the way a full
 * disk, a failing device or a lost mount would, below every writer (the results store, the
 * field file, the calibrated study, the VTK series) and below libhdf5 itself.
 *
 *   RFTDEM_FAULT_PATH    text the file's path must contain (required; nothing else is touched)
 *   RFTDEM_FAULT_OP      write | fsync | rename | close     (the kind to fail; unset: count only)
 *   RFTDEM_FAULT_AT      k >= 1: the k-th call of that kind on a matching file fails
 *   RFTDEM_FAULT_STICKY  1: that call and every later one of the kind fail (a full disk)
 *   RFTDEM_FAULT_REPORT  file to which the counts of every kind are written at exit
 *
 * A failed write returns -1 with ENOSPC, a failed fsync or close EIO, a failed rename EIO; a
 * "failed" close still closes the descriptor (as Linux does), so nothing leaks. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/uio.h>
#include <unistd.h>

enum kind { k_write, k_fsync, k_rename, k_close, k_kinds };
static const char* const kind_names[k_kinds] = {"write", "fsync", "rename", "close"};

static const char* filter;
static int target = -1;
static long at;
static int sticky;
static long counts[k_kinds];
static int initialised;

static void initialise(void) {
    if (initialised) return;
    initialised = 1;
    filter = getenv("RFTDEM_FAULT_PATH");
    const char* op = getenv("RFTDEM_FAULT_OP");
    const char* k = getenv("RFTDEM_FAULT_AT");
    const char* s = getenv("RFTDEM_FAULT_STICKY");
    if (op)
        for (int i = 0; i < k_kinds; ++i)
            if (strcmp(op, kind_names[i]) == 0) target = i;
    at = k ? atol(k) : 0;
    sticky = s && strcmp(s, "1") == 0;
}

static int path_matches(const char* path) {
    return filter && *filter && path && strstr(path, filter) != NULL;
}

static int fd_matches(int fd) {
    if (!filter || !*filter || fd < 0) return 0;
    char link[64], path[4096];
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    const ssize_t n = readlink(link, path, sizeof path - 1);
    if (n <= 0) return 0;
    path[n] = '\0';
    return path_matches(path);
}

/* Counts a matching call and says whether it is to fail. */
static int inject(enum kind kind, int matches) {
    initialise();
    if (!matches) return 0;
    const long n = ++counts[kind];
    if ((int)kind != target || at <= 0) return 0;
    return sticky ? n >= at : n == at;
}

typedef ssize_t (*write_fn)(int, const void*, size_t);
typedef ssize_t (*pwrite_fn)(int, const void*, size_t, off_t);
typedef ssize_t (*writev_fn)(int, const struct iovec*, int);
typedef int (*fd_fn)(int);
typedef int (*rename_fn)(const char*, const char*);

/* The next definition of `name` (libc's), looked up once. */
#define REAL(name, type)          \
    static type real_##name;      \
    if (!real_##name) real_##name = (type)dlsym(RTLD_NEXT, #name)

ssize_t write(int fd, const void* buffer, size_t size) {
    REAL(write, write_fn);
    if (inject(k_write, fd_matches(fd))) {
        errno = ENOSPC;
        return -1;
    }
    return real_write(fd, buffer, size);
}

ssize_t pwrite(int fd, const void* buffer, size_t size, off_t offset) {
    REAL(pwrite, pwrite_fn);
    if (inject(k_write, fd_matches(fd))) {
        errno = ENOSPC;
        return -1;
    }
    return real_pwrite(fd, buffer, size, offset);
}

ssize_t pwrite64(int fd, const void* buffer, size_t size, off_t offset) {
    REAL(pwrite64, pwrite_fn);
    if (inject(k_write, fd_matches(fd))) {
        errno = ENOSPC;
        return -1;
    }
    return real_pwrite64(fd, buffer, size, offset);
}

ssize_t writev(int fd, const struct iovec* vectors, int count) {
    REAL(writev, writev_fn);
    if (inject(k_write, fd_matches(fd))) {
        errno = ENOSPC;
        return -1;
    }
    return real_writev(fd, vectors, count);
}

int fsync(int fd) {
    REAL(fsync, fd_fn);
    if (inject(k_fsync, fd_matches(fd))) {
        errno = EIO;
        return -1;
    }
    return real_fsync(fd);
}

int fdatasync(int fd) {
    REAL(fdatasync, fd_fn);
    if (inject(k_fsync, fd_matches(fd))) {
        errno = EIO;
        return -1;
    }
    return real_fdatasync(fd);
}

int rename(const char* from, const char* to) {
    REAL(rename, rename_fn);
    if (inject(k_rename, path_matches(from) || path_matches(to))) {
        errno = EIO;
        return -1;
    }
    return real_rename(from, to);
}

int close(int fd) {
    REAL(close, fd_fn);
    const int fail = inject(k_close, fd_matches(fd));
    const int rc = real_close(fd);
    if (fail) {
        errno = EIO;
        return -1;
    }
    return rc;
}

__attribute__((destructor)) static void report(void) {
    initialise();
    const char* path = getenv("RFTDEM_FAULT_REPORT");
    if (!path || !*path) return;
    FILE* f = fopen(path, "w");
    if (!f) return;
    for (int i = 0; i < k_kinds; ++i) fprintf(f, "%s %ld\n", kind_names[i], counts[i]);
    fclose(f);
}
