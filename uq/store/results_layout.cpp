// What a results file holds, in HDF5: the realizations' columns, the summary, the field draws,
// the whole file written at once or read back; and the files written once (the field file of
// `rftdem field`, through Hdf5Writer). One of the two translation units with <H5Cpp.h>.
#include "uq/store/hdf5_columns.hpp"
#include "uq/store/hdf5_writer.hpp"
#include "uq/store/file_checks.hpp"
#include "uq/store/metrics.hpp"

namespace rftdem::uq::store_detail {

void create_realizations(const H5::Group& group, const RowCoordinates& coordinates) {
    write_scalar_attribute<std::int64_t>(group, "count", 0);
    realization_columns().for_each(
        [&](const auto& c) { create_field_column(group, c, kRowChunk); });
    // Offsets are signed in the file (the values fit easily): numpy's np.repeat(x, np.diff(o))
    // refuses unsigned 64-bit counts. Files with unsigned offsets read the same.
    create_growing<std::int64_t>(
        group, "curve_offsets", kRowChunk, "1",
        "row k's curve is [curve_offsets[k], curve_offsets[k+1]) of the curve_ datasets");
    create_growing<double>(group, "curve_displacement_m", kValueChunk, "m",
                           "plate displacement of the down-sampled curves, concatenated");
    create_growing<double>(group, "curve_force_n", kValueChunk, "N",
                           "plate force of the down-sampled curves, concatenated");
    create_growing<std::int64_t>(
        group, "break_offsets", kRowChunk, "1",
        "row k's bond breaks are [break_offsets[k], break_offsets[k+1]) of the break_ datasets");
    break_columns().for_each([&](const auto& c) { create_field_column(group, c, kValueChunk); });
    const std::vector<std::uint64_t> zero{0};
    put(group, "curve_offsets", 0, zero);
    put(group, "break_offsets", 0, zero);
    if (!coordinates.any()) return;
    const H5::Group coords = group.createGroup("coordinates");
    create_growing<double>(coords, "diameter_mm", kRowChunk, "mm",
                           "particle diameter d of the row");
    for (const auto& key : coordinates.keys) {
        const auto [unit, description] = unit_and_description(key, "sweep coordinate");
        const std::string text = description + " of the row's sweep point";
        create_growing<double>(coords, dataset_name(key), kRowChunk, unit.c_str(), text.c_str());
    }
}

// Writes `rows` after what the file holds (`extent`, advanced). The caller then makes them
// durable and only then writes the count (Appender::commit_count): a reader that finds
// count = n reads rows [0, n), whatever a later unfinished append has begun to write.
void put_realizations(const H5::Group& group, const std::vector<RealizationRecord>& rows,
                      const RowCoordinates& coordinates, RealizationExtent& extent) {
    realization_columns().for_each(
        [&](const auto& c) { put_field_column(group, rows, c, extent.rows); });
    std::vector<std::uint64_t> curve_offsets, break_offsets;
    std::vector<double> displacement, force;
    std::vector<BreakRecord> breaks;
    for (const auto& r : rows) {
        displacement.insert(displacement.end(), r.curve_displacement_m.begin(),
                            r.curve_displacement_m.end());
        force.insert(force.end(), r.curve_force_n.begin(), r.curve_force_n.end());
        breaks.insert(breaks.end(), r.breaks.begin(), r.breaks.end());
        curve_offsets.push_back(extent.curve_values + displacement.size());
        break_offsets.push_back(extent.breaks + breaks.size());
    }
    put(group, "curve_offsets", extent.rows + 1, curve_offsets);
    put(group, "curve_displacement_m", extent.curve_values, displacement);
    put(group, "curve_force_n", extent.curve_values, force);
    put(group, "break_offsets", extent.rows + 1, break_offsets);
    break_columns().for_each(
        [&](const auto& c) { put_field_column(group, breaks, c, extent.breaks); });
    if (coordinates.any()) {
        const H5::Group coords = group.openGroup("coordinates");
        put(coords, "diameter_mm", extent.rows, coordinates.column("diameter_mm", rows));
        for (const auto& key : coordinates.keys)
            put(coords, dataset_name(key), extent.rows, coordinates.column(key, rows));
    }
    extent.rows += rows.size();
    extent.curve_values += displacement.size();
    extent.breaks += breaks.size();
}

// Files written before the crack records have none: their records read with no breaks.
void read_breaks(const H5::Group& group, std::vector<RealizationRecord>& records) {
    if (!group.nameExists("break_offsets")) return;
    const std::size_t stored = rank_one_length(group.openDataSet("break_step"), "break_step");
    const auto offsets = read_offsets(group, "break_offsets", records.size(), stored);
    std::vector<BreakRecord> all(offsets.back());
    break_columns().for_each([&](const auto& c) { read_field_column(group, all, c); });
    for (std::size_t k = 0; k < records.size(); ++k)
        records[k].breaks.assign(all.begin() + static_cast<std::ptrdiff_t>(offsets[k]),
                                 all.begin() + static_cast<std::ptrdiff_t>(offsets[k + 1]));
}

// A group's row count, bounded before anything is allocated for it: a damaged or crafted count
// can claim no more rows than the group's `column` dataset has, nor than the file has bytes.
std::size_t row_count(const H5::Group& group, const char* what, const char* column) {
    const auto count = read_scalar_attribute<std::int64_t>(group, "count");
    if (count < 0) throw std::runtime_error(std::string("negative ") + what + " count");
    const hsize_t length = rank_one_length(group.openDataSet(column), column);
    hsize_t bytes = 0;
    if (const hid_t file = H5Iget_file_id(group.getId()); file >= 0) {
        if (H5Fget_filesize(file, &bytes) < 0) bytes = 0;
        H5Fclose(file);  // the reference H5Iget_file_id took
    }
    const auto n = static_cast<std::uint64_t>(count);
    if (n > length || (bytes > 0 && n > bytes))
        throw std::runtime_error(std::string(what) + " count " + std::to_string(count) +
                                 " exceeds what the file holds (" + std::to_string(length) +
                                 " rows of " + column + ", " + std::to_string(bytes) + " bytes)");
    return static_cast<std::size_t>(n);
}

std::vector<RealizationRecord> read_realizations(const H5::Group& group) {
    std::vector<RealizationRecord> records(row_count(group, "realization", "realization"));
    realization_columns().for_each([&](const auto& c) { read_field_column(group, records, c); });
    const std::size_t stored =
        rank_one_length(group.openDataSet("curve_displacement_m"), "curve_displacement_m");
    const auto offsets = read_offsets(group, "curve_offsets", records.size(), stored);
    const auto displacement = read_column<double>(group, "curve_displacement_m", offsets.back());
    const auto force = read_column<double>(group, "curve_force_n", offsets.back());
    for (std::size_t k = 0; k < records.size(); ++k) {
        const auto begin = static_cast<std::ptrdiff_t>(offsets[k]);
        const auto end = static_cast<std::ptrdiff_t>(offsets[k + 1]);
        records[k].curve_displacement_m.assign(displacement.begin() + begin,
                                               displacement.begin() + end);
        records[k].curve_force_n.assign(force.begin() + begin, force.begin() + end);
    }
    read_breaks(group, records);
    return records;
}

// ---- /summary ----
// Columns of named values: union of the names over all rows, NaN where a row lacks one.
void write_named_columns(const H5::Group& group, const std::vector<std::vector<NamedValue>>& rows,
                         const char* description) {
    std::map<std::string, std::vector<double>> columns;
    for (std::size_t k = 0; k < rows.size(); ++k) {
        for (const NamedValue& nv : rows[k]) {
            auto [it, inserted] = columns.try_emplace(
                dataset_name(nv.name), std::vector<double>(rows.size(), not_a_number));
            it->second[k] = nv.value;
        }
    }
    for (const auto& [name, values] : columns) {
        const auto [unit, text] = unit_and_description(name, description);
        write_column(group, name, values, unit.c_str(), text.c_str());
    }
}

std::vector<std::vector<NamedValue>> read_named_columns(const H5::Group& group, std::size_t rows) {
    std::vector<std::vector<NamedValue>> result(rows);
    const hsize_t objects = group.getNumObjs();
    for (hsize_t i = 0; i < objects; ++i) {
        const std::string name = group.getObjnameByIdx(i);
        const std::vector<double> values = read_column<double>(group, name, rows);
        for (std::size_t k = 0; k < rows; ++k) {
            if (!std::isnan(values[k])) result[k].push_back({name, values[k]});
        }
    }
    return result;
}

void write_summary(const H5::Group& group, const std::vector<SweepPointSummary>& summaries,
                   const std::vector<NamedValue>& study_metrics) {
    auto& rows = const_cast<std::vector<SweepPointSummary>&>(summaries);  // read only
    write_scalar_attribute<std::int64_t>(group, "count", static_cast<std::int64_t>(rows.size()));
    for (const NamedValue& metric : study_metrics) {
        write_scalar_attribute<double>(group, dataset_name(metric.name), metric.value);
    }
    std::vector<std::string> labels;
    for (const auto& s : rows) labels.push_back(s.label);
    write_string_column(group, "label", labels, "label of the sweep point");
    for (const auto& column : summary_int_columns()) {
        std::vector<int> values;
        for (auto& s : rows) values.push_back(column.field(s));
        write_column(group, column.name, values, column.unit, column.description);
    }
    for (const auto& column : summary_double_columns()) {
        std::vector<double> values;
        for (auto& s : rows) values.push_back(column.field(s));
        write_column(group, column.name, values, column.unit, column.description);
    }
    std::vector<int> sizes, dof;
    for (const auto& s : rows) {
        sizes.push_back(s.size_effect ? s.size_effect->sizes : 0);
        dof.push_back(s.size_effect ? s.size_effect->degrees_of_freedom : 0);
    }
    write_column(group, "size_effect_sizes", sizes, "1", "particle sizes in the fit (0: none)");
    write_column(group, "size_effect_degrees_of_freedom", dof, "1", "sizes - 2");
    for (const auto& column : size_effect_columns()) {
        std::vector<double> values;
        for (auto& s : rows)
            values.push_back(s.size_effect ? column.field(*s.size_effect) : not_a_number);
        write_column(group, column.name, values, column.unit, column.description);
    }
    std::vector<std::vector<NamedValue>> coordinates, metrics;
    for (const auto& s : rows) {
        coordinates.push_back(s.coordinates);
        metrics.push_back(s.metrics);
    }
    write_named_columns(group.createGroup("coordinates"), coordinates, "sweep coordinate");
    write_named_columns(group.createGroup("metrics"), metrics, "per-sweep-point metric");
}

std::vector<SweepPointSummary> read_summary(const H5::Group& group,
                                            std::vector<NamedValue>& study_metrics) {
    const std::size_t n = row_count(group, "summary", "label");
    std::vector<SweepPointSummary> rows(n);
    const std::vector<std::string> labels = read_string_column(group, "label");
    if (labels.size() != n) throw std::runtime_error("summary label has the wrong length");
    for (std::size_t k = 0; k < n; ++k) rows[k].label = labels[k];
    for (const auto& column : summary_int_columns()) {
        const auto values = read_column<int>(group, column.name, n);
        for (std::size_t k = 0; k < n; ++k) column.field(rows[k]) = values[k];
    }
    for (const auto& column : summary_double_columns()) {
        const auto values = read_column<double>(group, column.name, n);
        for (std::size_t k = 0; k < n; ++k) column.field(rows[k]) = values[k];
    }
    const auto sizes = read_column<int>(group, "size_effect_sizes", n);
    const auto dof = read_column<int>(group, "size_effect_degrees_of_freedom", n);
    for (std::size_t k = 0; k < n; ++k) {
        rows[k].lsq.sample_size = rows[k].mle.sample_size = rows[k].realizations;
        rows[k].mle.r_squared = not_a_number;
        if (sizes[k] > 0) {
            rows[k].size_effect = SizeEffectFit{};
            rows[k].size_effect->sizes = sizes[k];
            rows[k].size_effect->degrees_of_freedom = dof[k];
        }
    }
    for (const auto& column : size_effect_columns()) {
        const auto values = read_column<double>(group, column.name, n);
        for (std::size_t k = 0; k < n; ++k) {
            if (rows[k].size_effect) column.field(*rows[k].size_effect) = values[k];
        }
    }
    const auto coordinates = read_named_columns(group.openGroup("coordinates"), n);
    const auto metrics = read_named_columns(group.openGroup("metrics"), n);
    for (std::size_t k = 0; k < n; ++k) {
        rows[k].coordinates = coordinates[k];
        rows[k].metrics = metrics[k];
    }
    const int attributes = group.getNumAttrs();
    for (int i = 0; i < attributes; ++i) {
        H5::Attribute attribute = group.openAttribute(static_cast<unsigned>(i));
        const std::string name = attribute.getName();
        if (name == "count") continue;
        double value = 0;
        attribute.read(H5::PredType::NATIVE_DOUBLE, &value);
        study_metrics.push_back({name, value});
    }
    return rows;
}

void create_field_draws(const H5::Group& group) {
    write_scalar_attribute<std::int64_t>(group, "count", 0);
    field_draw_columns().for_each([&](const auto& c) { create_field_column(group, c, kRowChunk); });
}

// Draws [at, at + draws.size()); the count as for the realizations.
void put_field_draws(const H5::Group& group, const std::vector<FieldDrawRecord>& draws,
                     hsize_t at) {
    field_draw_columns().for_each([&](const auto& c) { put_field_column(group, draws, c, at); });
}

void write_file(const std::filesystem::path& path, const ResultsFile& contents) {
    write_new_file(path, file_access(true, true), [&](H5::H5File& file) {
        write_scalar_attribute<int>(file, "schema_version", schema_version);
        write_string_dataset(file, "study_text", contents.study_text);
        write_string_dataset(file, "rftdem_version", contents.rftdem_version);
        write_string_column(file, "rftdem_versions", contents.rftdem_versions,
                            "rftdem versions that wrote into this file, in order of first use");
        {
            const RowCoordinates coordinates(contents.study_text);
            const H5::Group realizations = file.createGroup("realizations");
            create_realizations(realizations, coordinates);
            RealizationExtent extent;
            put_realizations(realizations, contents.records, coordinates, extent);
            update_scalar_attribute<std::int64_t>(realizations, "count",
                                                  static_cast<std::int64_t>(extent.rows));
        }
        if (!contents.summaries.empty() || !contents.study_metrics.empty()) {
            write_summary(file.createGroup("summary"), contents.summaries, contents.study_metrics);
        }
        const H5::Group draws = file.createGroup("field_draws");
        create_field_draws(draws);
        put_field_draws(draws, contents.field_draws, 0);
        update_scalar_attribute<std::int64_t>(
            draws, "count", static_cast<std::int64_t>(contents.field_draws.size()));
    });
}

// A file another process is appending to, or one whose writer was killed, is marked open for
// writing in its superblock; HDF5 then opens it only as a SWMR reader, which sees the state of
// its last completed append.
// The id is for an Hdf5FileOwner (uq/store/hdf5_file.hpp), negative if neither open succeeds;
// `marked` says the file is marked open for writing (only a SWMR reader could open it).
hid_t open_for_reading(const std::filesystem::path& path, bool& marked) {
    const H5::FileAccPropList access = file_access();
    const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, access.getId());
    marked = id < 0;
    if (id >= 0) return id;
    // A SWMR reader retries a metadata read whose checksum fails, since a writer may be midway
    // (100 times by default, minutes on a damaged file); a few suffice for a writer's flush.
    H5Pset_metadata_read_attempts(access.getId(), 8);
    return H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, access.getId());
}

ResultsFile read_file(const std::filesystem::path& path) {
    bool marked = false;
    const Hdf5FileOwner owner(open_for_reading(path, marked), path.string());  // after `file`
    H5::H5File file(owner.id());
    if (!file.attrExists("schema_version") || !file.nameExists("study_text") ||
        !file.nameExists("realizations")) {
        throw std::runtime_error("not an rftdem results file");
    }
    const int version = read_scalar_attribute<int>(file, "schema_version");
    if (version > schema_version) {
        throw std::runtime_error("written with results schema " + std::to_string(version) +
                                 ", newer than this rftdem's " + std::to_string(schema_version));
    }
    ResultsFile contents;
    contents.marked_open_for_writing = marked;
    contents.study_text = read_string_dataset(file, "study_text");
    contents.rftdem_version = read_string_dataset(file, "rftdem_version");
    contents.rftdem_versions = read_string_column(file, "rftdem_versions");
    contents.records = read_realizations(file.openGroup("realizations"));
    if (file.nameExists("summary")) {
        contents.summaries = read_summary(file.openGroup("summary"), contents.study_metrics);
    }
    if (file.nameExists("field_draws")) {
        const H5::Group group = file.openGroup("field_draws");
        contents.field_draws.resize(row_count(group, "field draw", "realization"));
        field_draw_columns().for_each(
            [&](const auto& c) { read_field_column(group, contents.field_draws, c); });
    }
    file.close();
    // Rows appended during a run follow in the order they finished.
    const auto key = [](const auto& r) { return std::pair{r.sweep_point, r.realization}; };
    std::stable_sort(contents.records.begin(), contents.records.end(),
                     [&](const auto& a, const auto& b) { return key(a) < key(b); });
    std::stable_sort(contents.field_draws.begin(), contents.field_draws.end(),
                     [&](const auto& a, const auto& b) { return key(a) < key(b); });
    return contents;
}

// advice: what the user can do, after the reason (empty: nothing to add)
ResultsFile read_file_or_throw(const std::filesystem::path& path, const std::string& advice) {
    const std::string tail = advice.empty() ? std::string() : "; " + advice;
    if (const std::string damage = probe_damage(path); !damage.empty())
        throw std::runtime_error(path.string() + " is not a readable rftdem results file (" +
                                 damage + ")" + tail);
    try {
        return read_file(path);
    } catch (const H5::Exception& e) {
        throw hdf5_error(path, ("is not a readable rftdem results file" + tail).c_str(), e);
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(path.string() + " is not a readable rftdem results file (" +
                                 e.what() + ")" + tail);
    }
}

}  // namespace rftdem::uq::store_detail

namespace rftdem::uq {

struct Hdf5Writer::Impl {
    Hdf5FileOwner owner;  // declared first: released after the view
    H5::H5File file;
    explicit Impl(const std::filesystem::path& path)
        : owner(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT,
                          store_detail::file_access(false, true).getId()),
                path.string()),
          file(owner.id()) {}
};

namespace {
// Runs one HDF5 operation, its failure as an Hdf5WriteError with HDF5's own words.
template <class Op>
void guarded(const Op& op) {
    std::lock_guard lock(store_detail::hdf5_mutex());
    H5::Exception::dontPrint();
    try {
        op();
    } catch (const H5::Exception& e) {
        throw Hdf5WriteError(e.getDetailMsg());
    }
}

template <class T>
void scalar_attribute(H5::H5File& file, const std::string& object, const std::string& name,
                      T value) {
    guarded([&] { store_detail::write_scalar_attribute(file.openGroup(object), name, value); });
}

void describe(const H5::H5Object& object, const std::string& unit, const std::string& text) {
    store_detail::write_string_attribute(object, "unit", unit);
    store_detail::write_string_attribute(object, "description", text);
}
}  // namespace

Hdf5Writer::Hdf5Writer(const std::filesystem::path& path) {
    guarded([&] { impl_ = std::make_unique<Impl>(path); });
}

Hdf5Writer::~Hdf5Writer() {
    if (!impl_) return;
    std::lock_guard lock(store_detail::hdf5_mutex());
    try {
        impl_.reset();
    } catch (...) {
        impl_.release();  // a file HDF5 cannot close is left to the process exit
    }
}

void Hdf5Writer::group(const std::string& path) {
    guarded([&] { impl_->file.createGroup(path); });
}

void Hdf5Writer::attribute(const std::string& object, const std::string& name,
                           const std::string& value) {
    guarded([&] {
        store_detail::write_string_attribute(impl_->file.openGroup(object), name.c_str(), value);
    });
}

void Hdf5Writer::attribute(const std::string& object, const std::string& name, double value) {
    scalar_attribute(impl_->file, object, name, value);
}

void Hdf5Writer::attribute(const std::string& object, const std::string& name, std::int64_t value) {
    scalar_attribute(impl_->file, object, name, value);
}

void Hdf5Writer::dataset(const std::string& group, const std::string& name,
                         const std::vector<double>& values, const std::string& unit,
                         const std::string& description, std::size_t rows) {
    guarded([&] {
        hsize_t dims[2] = {rows, rows ? values.size() / rows : 0};
        H5::DataSpace space(rows > 1 ? 2 : 1, rows > 1 ? dims : &dims[1]);
        H5::DataSet ds =
            impl_->file.openGroup(group).createDataSet(name, H5::PredType::NATIVE_DOUBLE, space);
        if (!values.empty()) ds.write(values.data(), H5::PredType::NATIVE_DOUBLE);
        describe(ds, unit, description);
    });
}

void Hdf5Writer::dataset(const std::string& group, const std::string& name,
                         const std::vector<int>& values, const std::string& unit,
                         const std::string& description) {
    guarded([&] {
        hsize_t n = values.size();
        H5::DataSpace space(1, &n);
        H5::DataSet ds =
            impl_->file.openGroup(group).createDataSet(name, H5::PredType::NATIVE_INT, space);
        if (!values.empty()) ds.write(values.data(), H5::PredType::NATIVE_INT);
        describe(ds, unit, description);
    });
}

void Hdf5Writer::close() {
    guarded([&] {
        impl_->file.flush(H5F_SCOPE_LOCAL);
        impl_->file.close();
        impl_->owner.close();
        impl_.reset();
    });
}

std::optional<std::string> root_string_attribute(const std::filesystem::path& path,
                                                 const std::string& name) {
    std::lock_guard lock(store_detail::hdf5_mutex());
    H5::Exception::dontPrint();
    try {
        if (!H5::H5File::isHdf5(path.string())) return std::nullopt;
        const Hdf5FileOwner owner(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT),
                                  path.string());
        H5::H5File f(owner.id());
        H5::Group root = f.openGroup("/");
        if (!root.attrExists(name)) return std::nullopt;
        H5::Attribute a = root.openAttribute(name);
        std::string value;
        a.read(a.getStrType(), value);
        return value;
    } catch (const H5::Exception&) {
        return std::nullopt;
    }
}

}  // namespace rftdem::uq
