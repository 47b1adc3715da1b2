// The results store: one HDF5 file per study, crash-safe and resumable.
//
// Crash safety. The store keeps every record in memory. Appends go into the file in place:
// the /realizations and /field_draws datasets are chunked and grow, and the file is open in
// HDF5's single-writer/multiple-reader (SWMR) mode, in which HDF5 orders its metadata writes so
// that the file on disk is at every instant a consistent file. Each append writes its row,
// flushes and fsyncs, and only then writes the group's count attribute and syncs again (HDF5
// orders the metadata of one object, not of several, so the count must not be written with
// the rows it admits): a SIGKILL (or power loss) at any
// moment leaves a readable file holding every realization whose append() returned, and a
// concurrent reader sees the same. The rows past `count` that an unfinished append may have
// begun are not part of the file (readers take the first `count`). Whole rewrites by the
// rename protocol (write "<path>.tmp", fsync, rename() over <path>, fsync the folder) happen
// only when the store starts appending (which compacts the file and drops its summaries) and
// when it writes the summaries. A stale "<path>.tmp" from a killed run is ignored and removed
// by the next open. An advisory lock (flock on "<path>.lock", released by the kernel when the
// process dies) refuses a second process writing the same store at the same time (on a file
// system without flock the guard is skipped; HDF5's own file locking is off, see
// results_store.cpp). Measured (bench/uq/store_append, records with a 200-point curve and 300
// breaks, ext4): 3.6 ms per append whatever the size, 36 s for 10,000 records; rewriting the
// whole file per append cost 0.2 ms per stored record (200 ms at 1,000).
//
// Write errors (a full disk, an I/O error). Files are written without HDF5's raw-data caches,
// so a failed write fails the call that made it; the append then throws before its count is
// written, the file keeps its last committed state, and the run stops with the error once its
// threads have joined. A rewrite that fails leaves <path> as it was and removes the .tmp.
// tests/app/faults.py fails the k-th write, fsync, rename and close of a run's results file
// (once, or from k on like a full disk) and runs on a small tmpfs; no committed realization is
// lost or changed, and a rerun finishes the study.
//
// Damaged files. libhdf5 1.10 can crash or loop on a file with a few flipped metadata bits, so
// every read of an existing file (report, reuse, resume, Python) runs first in a child process:
// a child killed by a signal, or still reading after 60 s (plus 1 s per 20 MB), makes the file
// refused as damaged with one message; row counts are bounded by the datasets and the file size
// before anything is allocated. tests/app/damaged_files.py flips bytes across a file.
//
// While a run appends, or after one was killed, the file is marked open for writing: HDF5
// opens it only as a SWMR reader (h5py: h5py.File(path, "r", swmr=True); ResultsStore::read
// and `rftdem report` do so by themselves). Resuming the run, or its end, clears the mark.
// Rows appended during a run follow in the order they finished; the rewrite with the
// summaries at the end of a run sorts them by (sweep_point, realization).
//
// HDF5 schema (schema_version 1). Units in each dataset's "unit" attribute ("1" for
// dimensionless), a sentence in its "description" attribute. Strings are variable-length
// UTF-8.
//
//   /                       attribute schema_version (int32) = 1
//   /study_text             scalar string: the full study text, defaults filled in
//   /rftdem_version         scalar string: the rftdem version that created the file
//   /rftdem_versions        1-D strings: every version that opened the file for writing, in
//                           order of first use (more than one entry = a run resumed by another
//                           build)
//   /realizations/          one row per finished realization (see above for the order);
//                           attribute count (int64) = number of rows
//     sweep_point, realization                       int32
//     seed                                           uint64  seed of the cell's random streams:
//                                                    realization i draws stream (seed, i)
//     diameter_m                                     float64 m
//     crushing_force_n                               float64 N    F_p, peak force
//     crushing_strength_mpa                          float64 MPa  sigma = F_p / d^2
//     displacement_at_peak_m                         float64 m
//     bonds_total, bonds_broken_tension,
//     bonds_broken_shear                             int32
//     field_mean, field_cov, field_min, field_max,
//     field_weak_fraction                            float64 1    random-field coefficient
//     field_weak_count, field_bounded_friction_bonds uint64
//     time_step_s                                    float64 s
//     steps                                          int64
//     wall_seconds                                   float64 s
//     failed_by_drop                                 uint8   1 = force drop, 0 = displ. limit
//     coordinates/diameter_mm, coordinates/<key>     float64 per row: the row's diameter and
//                                                    its sweep point's value of each [[sweep]]
//                                                    key (e.g. coordinates/field.cov)
//     curve_offsets                                  int64, count + 1 entries: row k's curve
//                                                    is [curve_offsets[k], curve_offsets[k+1])
//     curve_displacement_m                           float64 m, all curves concatenated
//     curve_force_n                                  float64 N, all curves concatenated
//     break_offsets                                  int64, count + 1 entries: row k's bond
//                                                    breaks (the crack record) are
//                                                    [break_offsets[k], break_offsets[k+1])
//     break_step                                     int64   time step of the break
//     break_time_s, break_plate_displacement_m       float64 s, m
//     break_x_m, break_y_m, break_z_m                float64 m, contact point, particle frame
//                                                    (centre at the origin, z the loading axis)
//     break_tension                                  uint8   1 = tension, 0 = shear
//     break_coefficient                              float64 1, the bond's field coefficient
//                                                    (files without break_offsets: no breaks)
//   /field_draws/           one row per field draw of a cell (no crush; empty unless the
//                           study's estimator is control_variate); attribute count (int64)
//     sweep_point, realization                       int32
//     mean, min, low_mean, cap_mean                  float64 1  statistics of the particle's
//                                                    ball coefficients
//                                                    (uq/stats/control_variate.hpp)
//   /summary/               present once write_summaries() was called and no realization was
//                           appended since; one row per sweep point; attribute count (int64);
//                           study-level metrics as float64 attributes named after them
//     sweep_point, realizations                      int32
//     label                                          string  e.g. "field.cov=0.3, diameter=1.18mm"
//     diameter_m                                     float64 m
//     mean_crushing_strength_mpa,
//     sd_crushing_strength_mpa                       float64 MPa
//     lsq_weibull_modulus, lsq_r_squared             float64 1
//     lsq_characteristic_strength_mpa                float64 MPa
//     mle_weibull_modulus                            float64 1
//     mle_characteristic_strength_mpa                float64 MPa
//     bootstrap_confidence                           float64 1 (e.g. 0.95)
//     bootstrap_resamples, bootstrap_resamples_used  int32
//     {lsq,mle}_weibull_modulus_{lower,upper}        float64 1    percentile bootstrap
//     {lsq,mle}_characteristic_strength_mpa_{lower,upper}  float64 MPa
//     size_effect_sizes                              int32  0 = no size-effect fit for the row
//     size_effect_degrees_of_freedom                 int32  sizes - 2
//     size_effect_slope, size_effect_intercept,
//     size_effect_slope_standard_error,
//     size_effect_slope_{lower,upper},
//     size_effect_confidence, size_effect_r_squared  float64 (NaN where sizes = 0): slope b and
//                                                    intercept a of ln sigma_c = a + b ln d, with
//                                                    sigma_c in MPa and d in the unit the runner
//                                                    fitted (rftdem's runner: mm); t interval of
//                                                    b, NaN for 2 sizes
//     coordinates/<name>                             float64, one per row, NaN where the row
//                                                    lacks the coordinate (e.g. field.cov,
//                                                    field.sof_m, diameter_mm)
//     metrics/<name>                                 float64, likewise (e.g. error estimates);
//                                                    every coordinate and metric has its unit
//                                                    and a description
//
// In h5py: f["realizations/crushing_strength_mpa"][:], f["study_text"].asstr()[()].
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "uq/store/record.hpp"

namespace rftdem::uq {

// True once libhdf5 failed to close a file (a full disk or an I/O error at its last flush): the
// file stays in libhdf5's tables half freed, and the library's exit-time cleanup would read the
// freed memory. A program then ends without that cleanup (std::_Exit, after its output is
// flushed); what rftdem commits is on disk before any close, so nothing is lost by it.
bool hdf5_exit_cleanup_unsafe();
void mark_hdf5_exit_cleanup_unsafe();

// Everything a results file holds, as read by ResultsStore::read.
struct ResultsFile {
    std::string study_text;
    std::string rftdem_version;                // that created the file
    std::vector<std::string> rftdem_versions;  // every version that wrote into it
    std::vector<RealizationRecord> records;    // sorted by (sweep_point, realization)
    std::vector<SweepPointSummary> summaries;  // empty if none were written since the last append
    std::vector<NamedValue> study_metrics;
    std::vector<FieldDrawRecord> field_draws;  // sorted by (sweep_point, realization)
    // Marked open for writing: a run is writing it, or one was killed. Plain HDF5 tools
    // (h5ls, h5py without swmr=True) refuse it until a run resumes it or `h5clear -s` clears
    // the mark (safe once no run writes it: the committed rows are complete).
    bool marked_open_for_writing = false;
};

// Not copyable; movable. All member functions may be called from several threads (they are
// serialised internally; the HDF5 library is not thread-safe).
class ResultsStore {
  public:
    // Creates <path> (and its parent folders), or, if it exists, reads it and resumes. Throws
    // std::runtime_error, leaving any existing file untouched, if the file holds a different
    // study_text ("<path> holds results of a different study; use another output path or
    // delete it"), is not a readable rftdem results file, or is open for writing by another
    // process.
    //
    // `same_study`, when given, is asked about a stored text that differs from study_text: if
    // it says the two describe the same runs (an older text without keys added since, at
    // their defaults; a study extended to more realizations), the file is resumed and takes
    // the new text (its summaries are dropped, to be rewritten at the end of the run).
    using SameStudy = std::function<bool(const std::string& stored_text)>;
    static ResultsStore open(const std::filesystem::path& path, const std::string& study_text,
                             const std::string& rftdem_version, const SameStudy& same_study = {});

    // Reads a results file without opening it for writing (no lock, no study check).
    // Throws std::runtime_error if it is missing or unreadable.
    static ResultsFile read(const std::filesystem::path& path);

    ResultsStore(ResultsStore&&) noexcept;
    ResultsStore& operator=(ResultsStore&&) noexcept;
    ~ResultsStore();

    bool has(int sweep_point, int realization) const;
    std::size_t size() const;  // number of records

    // Adds a finished realization and makes it durable (on disk, fsynced) before returning.
    // Throws std::invalid_argument for a (sweep_point, realization) already stored or curves of
    // different lengths, std::runtime_error if the file cannot be written (then the record is
    // not added, and the file on disk is unchanged). Discards the summaries: they described the
    // records before this one.
    void append(const RealizationRecord& record);
    // Several finished realizations in one durable write (one pair of syncs for all): all of
    // them are stored, or, on any error, none (the same exceptions as above). A coordinator
    // that receives records faster than a sync takes stores what has arrived at once.
    void append(const std::vector<RealizationRecord>& batch);

    // Sorted by (sweep_point, realization).
    std::vector<RealizationRecord> records() const;

    // Adds field draws (the control variate's cheap statistics) in one durable write. Like
    // append(), they discard the summaries. Throws std::invalid_argument for a (sweep_point,
    // realization) already stored, std::runtime_error if the file cannot be written (nothing is
    // added).
    void append_field_draws(const std::vector<FieldDrawRecord>& draws);
    std::vector<FieldDrawRecord> field_draws() const;  // sorted by (sweep_point, realization)

    // Replaces the per-sweep-point summaries (and study-level metrics, stored as attributes of
    // /summary) and makes them durable. Names may not be empty; '/' in a name becomes '_'.
    void write_summaries(const std::vector<SweepPointSummary>& summaries,
                         const std::vector<NamedValue>& study_metrics = {});
    std::vector<SweepPointSummary> summaries() const;
    std::vector<NamedValue> study_metrics() const;  // as last written by write_summaries

    std::string study_text() const;
    std::string rftdem_version() const;  // that created the file
    const std::filesystem::path& path() const;

  private:
    struct Impl;
    explicit ResultsStore(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// A small self-describing table in its own HDF5 file (a calibration's history): the same
// crash-safe write as the results store, the study text and version beside the table.
//
//   /                   attributes schema_version (int32), kind (string, e.g. "calibration")
//   /study_text, /rftdem_version   scalar strings
//   /<group>/           attribute count (int64) = rows, one string attribute per entry of
//                       `attributes`; one float64 dataset per column with "unit" and
//                       "description" attributes
struct TableColumn {
    std::string name, unit, description;
    std::vector<double> values;
};
struct TableFile {
    std::string kind;
    std::string study_text;
    std::string rftdem_version;
    std::string group = "table";
    std::vector<std::pair<std::string, std::string>> attributes;
    std::vector<TableColumn> columns;
    std::size_t rows() const { return columns.empty() ? 0 : columns.front().values.size(); }
};

// Writes atomically (<path>.tmp, fsync, rename). Throws std::invalid_argument for columns of
// different lengths, std::runtime_error if the file cannot be written (the old file is kept).
void write_table_file(const std::filesystem::path& path, const TableFile& table);
// Reads one back (columns in the file's order, HDF5's: by name). Throws std::runtime_error.
TableFile read_table_file(const std::filesystem::path& path, const std::string& group);

}  // namespace rftdem::uq
