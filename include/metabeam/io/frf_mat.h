#pragma once
/// @file
/// Measured FRF matrices as MATLAB MAT files, laid out as MATLAB users save an `frd` model:
///
/// ```matlab
/// Frequency = sys.Frequency;  ResponseData = sys.ResponseData;  FrequencyUnit = sys.FrequencyUnit;
/// InputName = sys.InputName;  OutputName = sys.OutputName;
/// save('m.mat', 'Frequency', 'ResponseData', 'FrequencyUnit', 'InputName', 'OutputName');
/// ```
///
/// | variable          | class        | shape                 | meaning                           |
/// |-------------------|--------------|-----------------------|-----------------------------------|
/// | `Frequency`       | double, real | F×1 or 1×F            | abscissa, strictly increasing     |
/// | `ResponseData`    | double       | p×m×F                 | H(k)(i, j) = ResponseData(i,j,k)  |
/// | `FrequencyUnit`   | char         | 1×n                   | optional, default `Hz` (below)    |
/// | `TimeUnit`        | char         | 1×n                   | optional, only `seconds`          |
/// | `InputName`       | cell of char | m elements            | optional, default `u1…um`         |
/// | `OutputName`      | cell of char | p elements            | optional, default `y1…yp`         |
/// | `InputUnit`       | cell of char | m elements            | optional, default empty           |
/// | `OutputUnit`      | cell of char | p elements            | optional, default empty           |
/// | `InputNode`       | double, real | m elements, integers  | optional UFF node ids, default 0  |
/// | `InputDirection`  | double, real | m elements, integers  | optional UFF direction codes      |
/// | `OutputNode`      | double, real | p elements, integers  | optional UFF node ids, default 0  |
/// | `OutputDirection` | double, real | p elements, integers  | optional UFF direction codes      |
/// | `FunctionType`    | char         | 1×n                   | optional,
/// io::ToString(FunctionType), default `frf` |
///
/// `ResponseData` is MATLAB's column-major array, so entry (i, j, k) (0-based) is element
/// i + p·j + p·m·k, the same order as lti::FrequencyResponse::data(). It may be real (read as a
/// zero imaginary part) or complex. Besides rank 3 the reader accepts rank 2 in the two cases
/// MATLAB produces by dropping singleton dimensions: 1×F or F×1 when p = m = 1, and p×m when
/// F = 1. `FrequencyUnit` may be `Hz`, `kHz`, `MHz`, `rad/s`, `rpm`, `rad/TimeUnit` (MATLAB's
/// default, read as rad/s) or `cycles/TimeUnit` (read as Hz); the abscissa is converted
/// accordingly, and values in rad/s go into the grid without a round trip through Hz. Names
/// that are empty in the file get the defaults above. Other variables in the file are ignored.
///
/// The writer produces MAT v5 (readable by MATLAB, Octave and scipy.io.loadmat), uncompressed,
/// with `Frequency` in Hz as an F×1 column, `ResponseData` always complex and p×m×F (also for
/// F = 1), every optional variable above except `TimeUnit`, and a fixed header text, so the
/// same matrix always gives the same bytes. Doubles are stored as they are: a write followed
/// by a read gives the same values bit for bit. The reader takes MAT v5 (compressed or not) and
/// v7.3 (HDF5) files; v7.3 needs a matio built with HDF5, which Debian's libmatio is. MAT v4
/// files are refused.

#include <string>

#include "metabeam/io/frf_data.h"

namespace metabeam::io {

/// Reads an FRF matrix from a MAT v5 or v7.3 file laid out as in the table above.
/// Before matio sees a v5 file its structure is checked (the header, and every data element's
/// tag and dimensions against the bytes that remain, compressed variables after decompressing
/// them), and no variable is read whose dimensions claim more data than the file can hold, so
/// that corrupted or truncated files are refused with a message instead of reaching matio's
/// parser. For v7.3 files only the header and the variables' sizes are checked; the rest is up
/// to HDF5.
/// @throws std::invalid_argument naming the file and the variable if the file cannot be read,
///         is not a MAT v5/v7.3 file, is truncated or corrupted, lacks `Frequency` or
///         `ResponseData`, a variable has the wrong class (`Frequency` and `ResponseData` must be
///         double; names and units cell arrays of char), a shape does not match (the message
///         gives the expected and the actual dimensions), a cell array has the wrong length, the
///         frequencies are not strictly increasing and ≥ 0, a value is not finite, a node or
///         direction is not an integer, or `FrequencyUnit`/`FunctionType` is unknown.
FrfMatrix ReadFrfMat(const std::string& path);

/// Writes `m` as a MAT v5 file laid out as in the table above. The file is written under a
/// temporary name beside `path` (`path.tmp-<pid>`) and committed with io::CommitAtomically
/// (atomic_file.h), so `path` is never left half-written; the temporary file is removed on
/// failure.
/// @throws std::invalid_argument naming the file if `m.Validate()` fails or `path` cannot be
///         created or replaced; std::runtime_error if matio fails while writing.
void WriteFrfMat(const FrfMatrix& m, const std::string& path);

/// A human-readable summary of a MAT file for `metabeam convert --info`: the format version,
/// one line per variable (name, class, dimensions, real/complex, compressed) and then either
/// what ReadFrfMat understood (p×m×F, frequency range and unit, channels, function type) or
/// the reason it would refuse the file. Ends with a newline.
/// @throws std::invalid_argument naming the file if it cannot be read or is not a MAT v5/v7.3
///         file at all.
std::string DescribeFrfMat(const std::string& path);

}  // namespace metabeam::io
