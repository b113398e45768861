#pragma once
/// @file
/// Frequency responses of every channel as CSV, and measured FRF matrices in the same layout
/// with a small metadata header ("metabeam FRF CSV v1").
///
/// The layout, read and written alike:
///
/// ```text
/// # metabeam frf csv v1
/// # function: frf
/// # output: name=Vs1 node=101 direction=3 unit=V
/// # output: name=w_tip node=0 direction=0 unit=m
/// # input: name=Va1 node=1 direction=0 unit=V
/// f_hz,re(Vs1/Va1),im(Vs1/Va1),re(w_tip/Va1),im(w_tip/Va1)
/// 0.5,0.10000000000000001,-0.20000000000000001,1,0
/// 1.25,...
/// ```
///
/// - **Comment header** (optional): leading lines starting with `#`. `# metabeam frf csv v1`
///   names the format and version; `# key: value` lines carry metadata:
///
///   | key        | value                                          | default         |
///   |------------|------------------------------------------------|-----------------|
///   | `function` | io::ToString(FunctionType), e.g. `frf`         | `frf`           |
///   | `output`   | `name=… node=… direction=… unit=…`, one line per output, in order | from
///   columns | | `input`    | the same, one line per input, in order         | from columns    |
///
///   In `output`/`input` lines `name` is required; `node` and `direction` (UFF ids, integers,
///   direction in −6…6) default to 0 and `unit` to empty. Values are percent-encoded: `%`,
///   spaces, tabs, `=`, `,` and control characters are written as `%XX` (e.g. `unit=N%20m`).
///   Other comment lines (and other keys) are ignored. If the header declares outputs it must
///   declare inputs too, and then the columns must use exactly those names.
/// - **Column header**: `f_hz` (frequency in Hz), then for every output i and input j the
///   columns `re(OUT/IN)` and `im(OUT/IN)` with the channel names. The writer puts outputs
///   outer and inputs inner; the reader takes the pairs in any order but needs re and im of
///   every (output, input) pair exactly once, so that they form a full p×m matrix. Without a
///   comment header, outputs and inputs are the names in the columns in order of appearance
///   (a name must then hold no `/`); nodes and directions are 0 and units empty.
/// - **Rows**: one per frequency, strictly increasing and ≥ 0, every value finite; the values
///   have 17 significant digits, so they round-trip bit for bit. Fields are not quoted;
///   blanks (space, tab, CR, VT, FF) around fields, `\r` line ends, a UTF-8 byte-order mark and
///   blank lines are accepted on reading.

#include <string>

#include "metabeam/io/frf_data.h"
#include "metabeam/lti/frequency_response.h"

namespace metabeam::io {

/// The first line of the comment header written by FormatFrfCsv(const FrfMatrix&).
inline constexpr const char* kFrfCsvTag = "# metabeam frf csv v1";

/// CSV with one row per grid point: `f_hz`, then for every output i and input j (outputs
/// outer, inputs inner) the columns `re(OUT/IN)` and `im(OUT/IN)` with the channel names, for
/// example `f_hz,re(Vs1/Va1),im(Vs1/Va1),re(Vs1/Va2),...`. Values have 17 significant digits, so
/// they round-trip. No comment header; ParseFrfCsv() reads it with names from the columns.
std::string FormatFrfCsv(const lti::FrequencyResponse& response);

/// The layout above with the comment header (tag, function, one line per output and input)
/// and the column names from `m.outputs` and `m.inputs`.
/// @throws std::invalid_argument if `m.Validate()` fails, the matrix has no output, input or
///         frequency, or the channel names cannot be column names: one is empty, contains `,`
///         or a control character, or starts or ends with a blank; two outputs or two
///         inputs share a name; or names with `/` make a column header ambiguous.
std::string FormatFrfCsv(const FrfMatrix& m);

/// Parses the layout above. `source` names the text in messages (e.g. its file name).
/// @throws std::invalid_argument naming the source, the line and, where it applies, the column:
///         an unknown format version, a bad `function`/`output`/`input` line, a first column
///         that is not `f_hz`, a column header that is not re(A/B) or im(A/B), a name not
///         declared in the comment header, a repeated column, a re without its im (or the
///         reverse), entries missing for a full p×m matrix, a row with the wrong number of
///         fields, a field that is not a finite number, frequencies that are negative or not
///         strictly increasing, or no data rows.
FrfMatrix ParseFrfCsv(const std::string& text, const std::string& source = "FRF CSV");

/// Reads and parses a file. @throws std::invalid_argument as ParseFrfCsv, or naming the path if
/// it cannot be read.
FrfMatrix ReadFrfCsv(const std::string& path);

/// Writes FormatFrfCsv(m) atomically (atomic_file.h).
/// @throws std::invalid_argument as FormatFrfCsv or WriteFileAtomically; std::runtime_error if
///         writing fails midway.
void WriteFrfCsv(const FrfMatrix& m, const std::string& path);

}  // namespace metabeam::io
