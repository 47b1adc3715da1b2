// The results store: a results file appended in place, crash-safe, locked against a second
// writer; and the table files. One of the two translation units with <H5Cpp.h> (the other is
// results_layout.cpp, the file's layout).
#include "uq/store/results_store.hpp"
#include "uq/stats/control_variate.hpp"
#include "uq/store/hdf5_columns.hpp"
#include "uq/store/file_checks.hpp"
#include "uq/store/metrics.hpp"

#include "uq/study/paths.hpp"
#include "uq/study/study.hpp"

#include <H5Cpp.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <tuple>
#include <type_traits>

namespace rftdem::uq {

namespace {
std::atomic<bool> exit_cleanup_unsafe{false};
}
bool hdf5_exit_cleanup_unsafe() { return exit_cleanup_unsafe.load(); }
void mark_hdf5_exit_cleanup_unsafe() { exit_cleanup_unsafe.store(true); }

using namespace store_detail;

namespace {

void fsync_path(const std::filesystem::path& path, int flags) {
    const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
    if (fd < 0) throw system_error("cannot open " + path.string() + " to sync it");
    const int rc = ::fsync(fd);
    ::close(fd);
    if (rc != 0) throw system_error("cannot sync " + path.string());
}

// The crash-safe commit: write <path>.tmp, fsync, rename over <path>, fsync the folder. So
// <path> is always either the previous complete file or the new one. Caller holds hdf5_mutex().
template <class Writer>
void commit_atomically(const std::filesystem::path& path, const Writer& write) {
    const std::filesystem::path temporary = path.string() + ".tmp";
    const auto discard = [&] {
        std::error_code ignored;
        std::filesystem::remove(temporary, ignored);
    };
    try {
        write(temporary);
        fsync_path(temporary, O_RDONLY);
    } catch (const H5::Exception& e) {
        discard();
        throw hdf5_error(temporary, "cannot write the results file", e);
    } catch (...) {
        discard();
        throw;
    }
    if (std::rename(temporary.c_str(), path.c_str()) != 0) {
        const std::runtime_error error =
            system_error("cannot rename " + temporary.string() + " to " + path.string());
        discard();
        throw error;
    }
    std::filesystem::path folder = path.parent_path();
    if (folder.empty()) folder = ".";
    fsync_path(folder, O_RDONLY | O_DIRECTORY);
}

bool record_key_less(const RealizationRecord& a, const RealizationRecord& b) {
    return std::tie(a.sweep_point, a.realization) < std::tie(b.sweep_point, b.realization);
}

}  // namespace

// The file open for appending in SWMR mode: HDF5 orders its metadata writes so that the file
// on disk is at every instant a consistent file (a reader, or a kill, sees the last completed
// flush), and the count attributes, written after the rows, say which rows are complete.
struct Appender {
    Hdf5FileOwner owner;  // declared first: released after the view and the groups
    H5::H5File file;
    H5::Group realizations, draws;
    RowCoordinates coordinates;
    RealizationExtent extent;
    hsize_t draw_count = 0;
    int fd = -1;

    Appender(const std::filesystem::path& path, const ResultsFile& contents)
        // Opened in SWMR mode at once (not opened, then switched): in between, the file would
        // be marked open for writing but not for SWMR, which no reader can open.
        : owner(H5Fopen(path.c_str(), H5F_ACC_RDWR | H5F_ACC_SWMR_WRITE,
                        file_access(true, true).getId()),
                path.string()),
          file(owner.id()),
          coordinates(contents.study_text) {
        realizations = file.openGroup("realizations");
        draws = file.openGroup("field_draws");
        extent.rows = contents.records.size();
        for (const auto& r : contents.records) {
            extent.curve_values += r.curve_displacement_m.size();
            extent.breaks += r.breaks.size();
        }
        draw_count = contents.field_draws.size();
        void* handle = nullptr;
        if (H5Fget_vfd_handle(file.getId(), H5P_DEFAULT, &handle) < 0 || handle == nullptr)
            throw H5::FileIException("H5Fget_vfd_handle", "no file descriptor to sync");
        fd = *static_cast<int*>(handle);
    }
    // Flushes HDF5's caches (in SWMR order) and the kernel's.
    void sync(const std::filesystem::path& path) {
        file.flush(H5F_SCOPE_LOCAL);
        if (::fsync(fd) != 0) throw system_error("cannot sync " + path.string());
    }
    // The commit of an append: its rows durable first, then the count that admits them, then
    // that. HDF5 orders the metadata of one object in SWMR mode, not of several, so without the
    // first sync the count could reach the disk before a dataset's new extent.
    void commit_count(const std::filesystem::path& path, const H5::Group& group,
                      std::int64_t count) {
        sync(path);
        update_scalar_attribute<std::int64_t>(group, "count", count);
        sync(path);
    }
};

struct ResultsStore::Impl {
    std::filesystem::path path;
    int lock_fd = -1;
    ResultsFile contents;
    std::unique_ptr<Appender> appender;  // while appending in place
    mutable std::mutex mutex;

    ~Impl() {
        // Only a store that has appended holds an appender; one that open() gives up on is
        // destroyed under hdf5_mutex(), which must not be taken twice.
        if (appender) {
            std::lock_guard hdf5_lock(hdf5_mutex());
            try {
                appender.reset();  // closes the file cleanly (its superblock mark is cleared)
            } catch (...) {
            }
        }
        if (lock_fd >= 0) {
            // Removed while still held, then released: a process that opened the old file in
            // between finds, once it holds that lock, that the path names another file or none,
            // and starts over (open()), so two writers never hold "the" lock at once.
            ::unlink((path.string() + ".lock").c_str());
            ::close(lock_fd);  // releases the flock, after the file is closed
        }
    }

    std::filesystem::path temporary_path() const { return path.string() + ".tmp"; }

    // The whole file, rewritten by the rename protocol. Caller holds hdf5_mutex().
    void commit() {
        appender.reset();
        commit_atomically(path,
                          [this](const std::filesystem::path& t) { write_file(t, contents); });
    }

    // Appends go in place from here on: one rewrite (which also drops the summaries and the
    // study metrics, since new rows make them stale, and compacts whatever a killed writer
    // left), then SWMR mode. The running total of the invocations' wall time stays: it is still
    // what the rows before cost, and a writer killed before its summaries leaves it for the next.
    // Caller holds hdf5_mutex().
    Appender& appending() {
        if (appender) return *appender;
        contents.summaries.clear();
        std::erase_if(contents.study_metrics, [](const NamedValue& m) {
            return m.name != metric::run_total_wall_seconds.name;
        });
        commit();
        try {
            appender = std::make_unique<Appender>(path, contents);
        } catch (const H5::Exception& e) {
            throw hdf5_error(path, "cannot open the results file for appending", e);
        }
        return *appender;
    }

    // Runs one in-place append. On failure the file keeps its previous count (the partial rows
    // past it are not part of the file) and the appender is dropped: the next append starts
    // from a rewrite of what memory holds. Caller holds hdf5_mutex().
    template <class Write>
    void append_in_place(const Write& write) {
        Appender& a = appending();
        try {
            write(a);
        } catch (const H5::Exception& e) {
            drop_appender();
            throw hdf5_error(path, "cannot append to the results file", e);
        } catch (...) {
            drop_appender();
            throw;
        }
    }
    void drop_appender() {
        try {
            appender.reset();
        } catch (...) {
            appender.release();  // a file HDF5 cannot close is left to the process exit
        }
    }

    std::vector<RealizationRecord>::const_iterator find(int sweep_point, int realization) const {
        RealizationRecord key;
        key.sweep_point = sweep_point;
        key.realization = realization;
        return std::lower_bound(contents.records.begin(), contents.records.end(), key,
                                record_key_less);
    }
};

ResultsStore::ResultsStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ResultsStore::ResultsStore(ResultsStore&&) noexcept = default;
ResultsStore& ResultsStore::operator=(ResultsStore&&) noexcept = default;
ResultsStore::~ResultsStore() = default;

ResultsStore ResultsStore::open(const std::filesystem::path& path, const std::string& study_text,
                                const std::string& rftdem_version, const SameStudy& same_study) {
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    auto impl = std::make_unique<Impl>();
    impl->path = path;
    // Refuse what can be refused before anything is created beside the target: a folder, a
    // device or other special file (the rename would replace it), a file that is not a
    // results file or holds another study.
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    const bool exists = std::filesystem::exists(status);
    if (exists && !std::filesystem::is_regular_file(status))
        throw InputError(path.string() +
                         " is not a regular file (a folder, device or special file); give the "
                         "path of a results file");
    auto check_existing = [&]() {
        ResultsFile existing;
        try {
            existing = read_file_or_throw(path, "use another output path or delete it");
        } catch (const std::runtime_error& e) {
            throw InputError(e.what());
        }
        if (existing.study_text != study_text && !(same_study && same_study(existing.study_text)))
            throw InputError(path.string() + " holds results of a different study (" +
                             study_differences(existing.study_text, study_text) +
                             "); use another output path or delete it");
        return existing;
    };
    if (exists) check_existing();
    check_output_path(path, "results file");

    const std::filesystem::path lock_path = path.string() + ".lock";
    const bool lock_existed = std::filesystem::exists(lock_path, ec);
    for (int attempt = 0;; ++attempt) {
        impl->lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (impl->lock_fd < 0)
            throw InputError("cannot create the lock file " + lock_path.string() + ": " +
                             std::strerror(errno));
        // Only "held by someone else" refuses; a file system without flock (ENOLCK,
        // EOPNOTSUPP) runs unguarded rather than not at all.
        if (::flock(impl->lock_fd, LOCK_EX | LOCK_NB) != 0) {
            if (errno == EWOULDBLOCK) {
                ::close(impl->lock_fd);  // not ours to remove (~Impl): its holder's
                impl->lock_fd = -1;
                throw InputError(path.string() +
                                 " is being written by another rftdem process (it holds " +
                                 lock_path.string() + "); wait for it or use another output path");
            }
            break;
        }
        // The lock file is removed by its holder at the end (~Impl): the lock counts only if
        // the path still names the file locked.
        struct stat held {
        }, named{};
        if (::fstat(impl->lock_fd, &held) == 0 && ::stat(lock_path.c_str(), &named) == 0 &&
            held.st_dev == named.st_dev && held.st_ino == named.st_ino)
            break;
        ::close(impl->lock_fd);
        impl->lock_fd = -1;
        if (attempt >= 100)
            throw InputError("cannot hold the lock file " + lock_path.string() +
                             ": it keeps being replaced");
    }
    // From here a refusal removes the lock file if this call created it.
    auto refuse = [&](const InputError& e) {
        if (!lock_existed) std::filesystem::remove(lock_path, ec);
        throw e;
    };

    if (std::filesystem::exists(path)) {
        ResultsFile existing;
        try {
            existing = check_existing();  // again, now that the lock is held
        } catch (const InputError& e) {
            refuse(e);
        }
        impl->contents = std::move(existing);
        std::error_code ignored;  // a stale <path>.tmp of a killed run; we hold the lock
        std::filesystem::remove(impl->temporary_path(), ignored);
        auto& versions = impl->contents.rftdem_versions;
        bool changed = false;
        if (std::find(versions.begin(), versions.end(), rftdem_version) == versions.end()) {
            versions.push_back(rftdem_version);
            changed = true;
        }
        if (impl->contents.study_text != study_text) {
            // The same study in other words (see SameStudy): the file takes the new text.
            impl->contents.study_text = study_text;
            impl->contents.summaries.clear();  // they summarised the old text's runs
            changed = true;
        }
        if (changed) impl->commit();
    } else {
        impl->contents.study_text = study_text;
        impl->contents.rftdem_version = rftdem_version;
        impl->contents.rftdem_versions = {rftdem_version};
        impl->commit();
    }
    return ResultsStore(std::move(impl));
}

ResultsFile ResultsStore::read(const std::filesystem::path& path) {
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (!std::filesystem::exists(status)) {
        throw std::runtime_error(path.string() + ": no such results file");
    }
    // a FIFO would block the open forever, a device or a folder is no results file
    if (!std::filesystem::is_regular_file(status))
        throw std::runtime_error(path.string() +
                                 " is not a regular file (a folder, FIFO, device or other "
                                 "special file), so it is no results file");
    return read_file_or_throw(path, "");
}

bool ResultsStore::has(int sweep_point, int realization) const {
    std::lock_guard lock(impl_->mutex);
    const auto it = impl_->find(sweep_point, realization);
    return it != impl_->contents.records.end() && it->sweep_point == sweep_point &&
           it->realization == realization;
}

std::size_t ResultsStore::size() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.records.size();
}

void ResultsStore::append(const RealizationRecord& record) { append(std::vector{record}); }

void ResultsStore::append(const std::vector<RealizationRecord>& batch) {
    if (batch.empty()) return;
    for (const auto& record : batch)
        if (record.curve_displacement_m.size() != record.curve_force_n.size())
            throw std::invalid_argument("ResultsStore::append: curve of " +
                                        std::to_string(record.curve_displacement_m.size()) +
                                        " displacements but " +
                                        std::to_string(record.curve_force_n.size()) + " forces");
    std::lock_guard hdf5_lock(hdf5_mutex());
    std::lock_guard lock(impl_->mutex);
    auto& records = impl_->contents.records;
    auto stored = [&](int sweep_point, int realization) {
        const auto it = impl_->find(sweep_point, realization);
        return it != records.end() && it->sweep_point == sweep_point &&
               it->realization == realization;
    };
    for (std::size_t i = 0; i < batch.size(); ++i) {
        const auto& record = batch[i];
        bool twice = stored(record.sweep_point, record.realization);
        for (std::size_t j = 0; j < i && !twice; ++j)
            twice = batch[j].sweep_point == record.sweep_point &&
                    batch[j].realization == record.realization;
        if (twice)
            throw std::invalid_argument("ResultsStore::append: sweep point " +
                                        std::to_string(record.sweep_point) + ", realization " +
                                        std::to_string(record.realization) + " is already stored");
    }
    impl_->appending();  // before the records join memory: a first append rewrites the file
    for (const auto& record : batch)
        records.insert(impl_->find(record.sweep_point, record.realization), record);
    try {
        // One commit for the whole batch: its rows, then the count that admits them all.
        impl_->append_in_place([&](Appender& a) {
            put_realizations(a.realizations, batch, a.coordinates, a.extent);
            a.commit_count(impl_->path, a.realizations, static_cast<std::int64_t>(a.extent.rows));
        });
    } catch (...) {
        for (const auto& record : batch)
            records.erase(impl_->find(record.sweep_point, record.realization));
        throw;
    }
}

void ResultsStore::append_field_draws(const std::vector<FieldDrawRecord>& draws) {
    if (draws.empty()) return;
    std::lock_guard hdf5_lock(hdf5_mutex());
    std::lock_guard lock(impl_->mutex);
    auto& all = impl_->contents.field_draws;
    const auto key = [](const FieldDrawRecord& d) {
        return std::pair{d.sweep_point, d.realization};
    };
    auto merged = all;
    merged.insert(merged.end(), draws.begin(), draws.end());
    std::stable_sort(merged.begin(), merged.end(),
                     [&](const auto& a, const auto& b) { return key(a) < key(b); });
    if (std::adjacent_find(merged.begin(), merged.end(), [&](const auto& a, const auto& b) {
            return key(a) == key(b);
        }) != merged.end())
        throw std::invalid_argument(
            "ResultsStore::append_field_draws: a (sweep point, realization) is already stored");
    impl_->appending();
    std::swap(all, merged);
    try {
        impl_->append_in_place([&](Appender& a) {
            put_field_draws(a.draws, draws, a.draw_count);
            a.draw_count += draws.size();
            a.commit_count(impl_->path, a.draws, static_cast<std::int64_t>(a.draw_count));
        });
    } catch (...) {
        std::swap(all, merged);
        throw;
    }
}

std::vector<FieldDrawRecord> ResultsStore::field_draws() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.field_draws;
}

std::vector<RealizationRecord> ResultsStore::records() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.records;
}

void ResultsStore::write_summaries(const std::vector<SweepPointSummary>& summaries,
                                   const std::vector<NamedValue>& study_metrics) {
    for (const auto& s : summaries) {
        for (const auto& nv : s.coordinates) dataset_name(nv.name);  // throws on an empty name
        for (const auto& nv : s.metrics) dataset_name(nv.name);
    }
    for (const auto& nv : study_metrics) {
        if (dataset_name(nv.name) == "count") {
            throw std::invalid_argument("ResultsStore: \"count\" is reserved in /summary");
        }
    }
    std::lock_guard hdf5_lock(hdf5_mutex());
    std::lock_guard lock(impl_->mutex);
    auto saved_summaries = std::move(impl_->contents.summaries);
    auto saved_metrics = std::move(impl_->contents.study_metrics);
    impl_->contents.summaries = summaries;
    impl_->contents.study_metrics = study_metrics;
    try {
        impl_->commit();
    } catch (...) {
        impl_->contents.summaries = std::move(saved_summaries);
        impl_->contents.study_metrics = std::move(saved_metrics);
        throw;
    }
}

std::vector<SweepPointSummary> ResultsStore::summaries() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.summaries;
}

std::vector<NamedValue> ResultsStore::study_metrics() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.study_metrics;
}

std::string ResultsStore::study_text() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.study_text;
}

std::string ResultsStore::rftdem_version() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->contents.rftdem_version;
}

const std::filesystem::path& ResultsStore::path() const { return impl_->path; }

void write_table_file(const std::filesystem::path& path, const TableFile& table) {
    for (const auto& c : table.columns)
        if (c.values.size() != table.rows())
            throw std::invalid_argument("write_table_file: column " + c.name + " has " +
                                        std::to_string(c.values.size()) + " rows, the first has " +
                                        std::to_string(table.rows()));
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
    commit_atomically(path, [&](const std::filesystem::path& t) {
        write_new_file(t, file_access(false, true), [&](H5::H5File& file) {
            write_scalar_attribute<int>(file, "schema_version", schema_version);
            write_string_attribute(file, "kind", table.kind);
            write_string_dataset(file, "study_text", table.study_text);
            write_string_dataset(file, "rftdem_version", table.rftdem_version);
            H5::Group group = file.createGroup(table.group);
            write_scalar_attribute<std::int64_t>(group, "count",
                                                 static_cast<std::int64_t>(table.rows()));
            for (const auto& [name, value] : table.attributes)
                write_string_attribute(group, name.c_str(), value);
            for (const auto& c : table.columns)
                write_column(group, dataset_name(c.name), c.values, c.unit.c_str(),
                             c.description.c_str());
        });
    });
}

TableFile read_table_file(const std::filesystem::path& path, const std::string& group_name) {
    std::lock_guard hdf5_lock(hdf5_mutex());
    H5::Exception::dontPrint();
    try {
        const Hdf5FileOwner owner(H5Fopen(path.c_str(), H5F_ACC_RDONLY, file_access().getId()),
                                  path.string());
        H5::H5File file(owner.id());
        if (!file.attrExists("kind") || !file.nameExists(group_name))
            throw std::runtime_error(path.string() + " holds no table '" + group_name + "'");
        TableFile table;
        table.group = group_name;
        H5::Attribute kind = file.openAttribute("kind");
        kind.read(kind.getStrType(), table.kind);
        table.study_text = read_string_dataset(file, "study_text");
        table.rftdem_version = read_string_dataset(file, "rftdem_version");
        H5::Group group = file.openGroup(group_name);
        for (int i = 0; i < group.getNumAttrs(); ++i) {
            H5::Attribute a = group.openAttribute(static_cast<unsigned>(i));
            if (a.getTypeClass() != H5T_STRING) continue;
            std::string value;
            a.read(a.getStrType(), value);
            table.attributes.emplace_back(a.getName(), value);
        }
        for (hsize_t i = 0; i < group.getNumObjs(); ++i) {
            TableColumn c;
            c.name = group.getObjnameByIdx(i);
            H5::DataSet d = group.openDataSet(c.name);
            auto text = [&](const char* name) {
                std::string v;
                if (d.attrExists(name)) {
                    H5::Attribute a = d.openAttribute(name);
                    a.read(a.getStrType(), v);
                }
                return v;
            };
            c.unit = text("unit");
            c.description = text("description");
            c.values = read_column<double>(group, c.name, std::numeric_limits<std::size_t>::max());
            table.columns.push_back(std::move(c));
        }
        return table;
    } catch (const H5::Exception& e) {
        throw hdf5_error(path, "is not a readable rftdem table file", e);
    }
}

}  // namespace rftdem::uq
