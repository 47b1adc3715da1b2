#pragma once
// Multi-fidelity Monte Carlo (docs/model.md 5): a cheap crush of the same field (a faster
// plate, a coarser packing) as a control variate for the reference crush.
//
// Two results files of the same study seed and field: the high fidelity, n crushes per cell,
// and the low fidelity, M >= n crushes per cell whose first realizations are the same fields
// (the realization index pairs them). ln(sigma) of the high fidelity is regressed on ln(sigma)
// of the low fidelity over the n pairs, and the M low-fidelity crushes give the control's mean
// and spread (uq/stats/control_variate.hpp, with the low-fidelity strength as the one control
// statistic). The low fidelity's own bias cancels: only its correlation with the reference
// matters.
//
// The cost of a crush is its work, steps x bonds of the particle (the kernel's cost per step
// grows with the bonds and contacts), so that two files run under different loads compare
// fairly; the wall seconds are printed beside it. With the correlation rho of ln(sigma)
// between the fidelities and the cost ratio w = low / high, the mean of ln(sigma) reaches a
// given variance at the fraction
//
//     (sqrt(1 - rho^2) + sqrt(w rho^2))^2
//
// of the plain Monte Carlo cost, with M / n = sqrt(rho^2 / (w (1 - rho^2))) low-fidelity crushes
// per reference crush (Peherstorfer, Willcox and Gunzburger 2016, two models): the predicted
// saving. The measured one is that of the run at hand, from the bootstrap intervals: a plain
// run needs n x (plain width / multi-fidelity width)^2 reference crushes for the same interval,
// against the n reference and M low-fidelity crushes spent.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "uq/stats/control_variate.hpp"
#include "uq/store/record.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq {

struct FidelityCell {
    std::string label;
    int pairs = 0;               // n: realizations crushed at both fidelities
    int low_crushes = 0;         // M: low-fidelity crushes of the cell (the pairs included)
    double correlation = 0;      // of ln(sigma) between the fidelities over the pairs
    double low_bias = 0;         // geometric mean of sigma_low / sigma_high over the pairs
    double cost_ratio = 0;       // w: work of a low-fidelity crush over a reference crush's
    double seconds_ratio = 0;    // the same in wall seconds
    double high_seconds = 0;     // mean wall seconds of a reference crush
    double optimal_ratio = 0;    // M / n at the least cost for a given variance
    double predicted_cost = 0;   // multi-fidelity cost / plain cost at that ratio
    double measured_saving = 0;  // plain cost / this run's cost, same sigma_c interval
    ControlVariateFit fit;       // plain moments of the n crushes and the multi-fidelity estimate
};

struct FidelityOptions {
    int resamples = 1000;
    double confidence = 0.95;
    std::uint64_t seed = 1;  // of the bootstrap
};

// Why the two studies cannot hold the same fields (a different seed, stream mode, field section
// or list of cells), naming what differs; "" when they can.
std::string fidelity_difference(const Study& high, const Study& low);

// The low-fidelity results file of a study's results file: <stem>.low<extension> beside it.
std::filesystem::path low_fidelity_path(const std::filesystem::path& results);

// Pairs the two files cell by cell and fits. Throws std::invalid_argument when they cannot hold
// the same fields (a different seed, stream mode, field section or list of cells), naming what
// differs, or when a cell has fewer than 3 pairs or no more low-fidelity crushes than pairs.
// Only failed crushes take part.
std::vector<FidelityCell> multi_fidelity(const Study& high,
                                         const std::vector<RealizationRecord>& high_records,
                                         const Study& low,
                                         const std::vector<RealizationRecord>& low_records,
                                         const FidelityOptions& options = {});

// The per-cell table of `rftdem report --low-fidelity`.
std::string multi_fidelity_table(const std::vector<FidelityCell>& cells);

}  // namespace rftdem::uq
