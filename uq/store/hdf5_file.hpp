// An HDF5 file that is closed exactly once, for the writers of uq/ (the results store and the
// field file); included by their .cpp files only, so that <H5Cpp.h> stays out of the rest.
//
// Why: when the final flush of H5Fclose fails (a full disk, an I/O error), libhdf5 1.10 frees
// part of the file's state but keeps the id, and a second H5Fclose of that id reads freed
// memory. H5::H5File's destructor makes that second call after a close() that threw. Here the
// owner holds the id and releases it once, whatever the outcome; the H5::H5File objects the
// writers use are views (H5::H5File(hid_t) takes a reference of its own), released before it.
#pragma once

#include <H5Cpp.h>

#include <string>

#include "uq/store/results_store.hpp"

namespace rftdem::uq {

class Hdf5FileOwner {
  public:
    // id: from H5Fcreate or H5Fopen; a negative id (their failure) throws what HDF5 reported.
    Hdf5FileOwner(hid_t id, const std::string& path) : id_(id) {
        if (id_ < 0) throw H5::FileIException("H5Fopen", "cannot create or open " + path);
    }
    Hdf5FileOwner(const Hdf5FileOwner&) = delete;
    Hdf5FileOwner& operator=(const Hdf5FileOwner&) = delete;
    ~Hdf5FileOwner() {
        if (id_ >= 0 && H5Fclose(id_) < 0) mark_hdf5_exit_cleanup_unsafe();
    }
    hid_t id() const { return id_; }
    // Flushes and closes; throws if HDF5 could not (the file's last writes are then lost). Every
    // view must be closed or destroyed first.
    void close() {
        const hid_t id = id_;
        id_ = -1;
        if (H5Fclose(id) < 0) {
            mark_hdf5_exit_cleanup_unsafe();
            throw H5::FileIException("H5Fclose", "cannot flush and close the file");
        }
    }

  private:
    hid_t id_;
};

// The file-access settings of every file the writers create: no raw-data caches, so that a
// failed write (a full disk) fails the call that made it, which the writer sees and reports,
// instead of a later close whose error HDF5's C++ destructors print and drop (the rows would
// then be committed as zeros). The metadata stays cached until an explicit flush.
inline void write_through(H5::FileAccPropList& access) {
    H5Pset_cache(access.getId(), 0, 0, 0, 0.75);  // chunk cache: 0 bytes
    H5Pset_sieve_buf_size(access.getId(), 0);     // contiguous datasets: no sieve buffer
}

}  // namespace rftdem::uq
