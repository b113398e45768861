#pragma once
/// @file
/// Universal File Format (UFF) dataset 58, "function at nodal DOF", in its ASCII form and its
/// binary form 58b (docs/theory.md §9): the format in which modal-test software exchanges time
/// responses, spectra and FRFs, one function of one response/reference DOF pair per dataset.
///
/// A UFF file is a sequence of datasets, each enclosed in two lines holding `-1` in columns 1-6;
/// the line after the opening `-1` holds the dataset number in columns 1-6 (`58`, or `58b` for
/// the binary form). Dataset 58 then has 11 header records and the data (record 12):
///
/// | record | Fortran format               | content                                     |
/// |--------|------------------------------|---------------------------------------------|
/// | 1-5    | 80A1                         | ID lines 1-5 (free text; 3: often a date)   |
/// | 6      | 2(I5,I10),2(1X,10A1,I10,I4)  | function type, function id, version, load   |
/// |        |                              | case; response entity, node, direction;     |
/// |        |                              | reference entity, node, direction           |
/// | 7      | 3I10,3E13.5                  | ordinate type, number of points, spacing    |
/// |        |                              | (1 even, 0 uneven), x min, dx, z-axis value |
/// | 8-11   | I10,3I5,2(1X,20A1)           | axis: data type, length, force, temperature |
/// |        |                              | unit exponents, label, unit — for abscissa, |
/// |        |                              | ordinate numerator, denominator, z axis     |
/// | 12     | see `Uff58Record::y`         | the data                                    |
///
/// The 58b identifier line is `58b` followed by I6,I6,I12,I12 and four unused fields: byte order
/// (1 little endian, 2 big endian), floating-point format (2 IEEE 754; 1 VAX and 3 IBM are not
/// read), number of ASCII lines that follow (11), number of bytes of binary data after them.
/// The binary data are the values of record 12 in the same order, each a 4-byte float for
/// single precision and an 8-byte double for double precision (abscissa values included), with
/// the closing `-1` right after them.

#include <complex>
#include <string>
#include <string_view>
#include <vector>

#include "metabeam/io/frf_data.h"

namespace metabeam::io {

/// One dataset 58 as stored: every header field of records 1-11 and the data of record 12.
///
/// Function types (record 6 field 1; the ones with an `FrfMatrix` counterpart are marked):
///
/// | code | function                 | FunctionType       | code | function                  |
/// |------|--------------------------|--------------------|------|---------------------------|
/// | 0    | general or unknown       |                    | 15   | stress/cycles             |
/// | 1    | time response            | kTimeResponse      | 16   | strain/cycles             |
/// | 2    | auto spectrum            | kAutoSpectrum      | 17   | orbit                     |
/// | 3    | cross spectrum           | kCrossSpectrum     | 18   | mode indicator function   |
/// | 4    | frequency response (FRF) | kFrf               | 19   | force pattern             |
/// | 5    | transmissibility         | kTransmissibility  | 20   | partial power             |
/// | 6    | coherence                | kCoherence         | 21   | partial coherence         |
/// | 7    | auto correlation         |                    | 22   | eigenvalue                |
/// | 8    | cross correlation        |                    | 23   | eigenvector               |
/// | 9    | power spectral density   | kPsd               | 24   | shock response spectrum   |
/// | 10   | energy spectral density  |                    | 25   | FIR filter                |
/// | 11   | probability density      |                    | 26   | multiple coherence        |
/// | 12   | spectrum                 |                    | 27   | order function            |
/// | 13   | cumulative frequency     |                    | 28   | phase compensation        |
/// | 14   | peaks valley             |                    |      |                           |
///
/// Direction codes (record 6): 0 scalar, 1 +X, 2 +Y, 3 +Z, 4 +X rotation, 5 +Y rotation,
/// 6 +Z rotation, and the negatives for the negative directions.
///
/// Text fields keep their bytes as stored (trailing blanks removed; entity names, labels and
/// units also lose leading blanks): a Latin-1 `g²/Hz` stays the bytes `67 B2 2F 48 7A`.
struct Uff58Record {
  /// One of records 8-11: the data characteristics of an axis.
  struct Axis {
    int type = 0;        ///< specific data type (0 unknown, 17 time, 18 frequency, 12 accel., …)
    int length_exp = 0;  ///< exponent of length in the unit (e.g. 1 for m/s²)
    int force_exp = 0;   ///< exponent of force in the unit
    int temp_exp = 0;    ///< exponent of temperature in the unit
    std::string label;   ///< axis label, up to 20 bytes
    std::string unit;    ///< unit label, up to 20 bytes ("Hz", "m/s^2", "NONE", …)
  };

  std::string id1, id2, id3, id4, id5;  ///< records 1-5, up to 80 bytes each
  int function_type = 0;                ///< record 6 field 1, see the table above
  int function_id = 0;                  ///< record 6 field 2
  int version = 0;                      ///< record 6 field 3 (version or sequence number)
  int load_case = 0;                    ///< record 6 field 4 (0: single-point excitation)
  std::string response_entity;          ///< record 6 field 5, up to 10 bytes ("NONE" if unused)
  int response_node = 0;                ///< record 6 field 6
  int response_direction = 0;           ///< record 6 field 7, a direction code
  std::string reference_entity;         ///< record 6 field 8, up to 10 bytes
  int reference_node = 0;               ///< record 6 field 9
  int reference_direction = 0;          ///< record 6 field 10
  /// Record 7 field 1: 2 real single, 4 real double, 5 complex single, 6 complex double.
  int ordinate_type = 2;
  bool even = true;     ///< record 7 field 3: even abscissa spacing (x = x_min + k·dx)
  double x_min = 0.0;   ///< record 7 field 4: first abscissa value (even spacing)
  double dx = 0.0;      ///< record 7 field 5: abscissa increment (even spacing)
  double z_axis = 0.0;  ///< record 7 field 6: z-axis value (e.g. rpm of an order function)
  Axis abscissa;        ///< record 8
  Axis ordinate;        ///< record 9: ordinate, or its numerator
  Axis denominator;     ///< record 10: ordinate denominator (e.g. the force of an FRF)
  Axis z;               ///< record 11
  /// The abscissa, one value per point; for even spacing x_min + k·dx, filled by the reader
  /// and not written by FormatUff58 (AssembleFrfMatrix computes it if an even record leaves it
  /// empty).
  std::vector<double> x;
  /// The ordinate, one value per point (imaginary part 0 for real data). Record 12 holds, per
  /// ordinate type and spacing (values per line in ASCII, in this order; 58b has the same order):
  ///
  /// | ordinate type       | even                     | uneven                        |
  /// |---------------------|--------------------------|-------------------------------|
  /// | 2 real single       | 6E13.5: y                | 6E13.5: x, y pairs            |
  /// | 4 real double       | 4E20.12: y               | 2(E13.5,E20.12): x, y pairs   |
  /// | 5 complex single    | 6E13.5: re, im pairs     | 6E13.5: x, re, im triplets    |
  /// | 6 complex double    | 4E20.12: re, im pairs    | E13.5,2E20.12: x, re, im      |
  std::vector<std::complex<double>> y;
  int line = 0;         ///< line of the dataset number in the source (0 if built in memory)
  bool binary = false;  ///< read from a 58b dataset (FormatUff58 always writes ASCII)

  /// Ordinate type 5 or 6.
  bool complex() const { return ordinate_type == 5 || ordinate_type == 6; }
  /// Ordinate type 4 or 6.
  bool double_precision() const { return ordinate_type == 4 || ordinate_type == 6; }
};

/// The datasets 58 of a file, in file order, and what the reader passed over.
struct Uff58File {
  std::vector<Uff58Record> records;
  /// One sentence per dataset of another type ("dataset 151 at line 12 skipped.") and per
  /// tolerated irregularity (a dataset not closed by -1 at the end of the file, stray line
  /// breaks before the closing -1 of a 58b dataset).
  std::vector<std::string> notes;
};

/// The name of a function-type code ("frequency response function", "coherence", …) from the
/// table at Uff58Record; "unknown function type" for codes outside 0…28.
std::string_view Uff58FunctionName(int function_type);
/// The UFF function-type code of a FunctionType: kTimeResponse 1, kAutoSpectrum 2,
/// kCrossSpectrum 3, kFrf 4, kTransmissibility 5, kCoherence 6, kPsd 9.
int Uff58FunctionCode(FunctionType type);

/// Reads the file at `path` (bytes as stored) and parses it with ParseUff58, `path` being the
/// source named in messages.
/// @throws std::invalid_argument if the file cannot be read, or as ParseUff58.
Uff58File ReadUff58(const std::string& path);

/// Parses every dataset 58 and 58b in `bytes`; datasets of other numbers are skipped with a
/// note (binary ones by their announced byte count). What the reader tolerates, beyond the
/// letter of the format, because commercial tools write it:
///
/// | irregularity                                   | reading                                   |
/// |------------------------------------------------|-------------------------------------------|
/// | CRLF line ends                                 | the CR is dropped                         |
/// | a UTF-8 byte-order mark before the first `-1`  | passed over                               |
/// | numeric header fields touching each other      | records 6-11 are read by column           |
/// | numeric header misaligned (58b line, record 7) | read split at blanks if columns fail      |
/// | data values touching ("-1.4E-02-1.7E-02")      | split before a sign that follows no       |
/// |                                                | exponent letter, else read by column      |
/// | Fortran `D` exponents, a leading `+`           | read as numbers                           |
/// | blank lines between or inside datasets         | skipped                                   |
/// | CR/LF bytes between 58b data and closing `-1`  | skipped, with a note                      |
/// | the last dataset not closed by `-1`            | accepted once its data are complete, note |
/// | non-ASCII bytes in text records                | kept as bytes                             |
///
/// Big-endian and little-endian 58b are read on any host. NaN and infinite values are kept as
/// read. Nothing is allocated beyond what the remaining input can hold: a header announcing
/// more points than there are bytes left is an error before any allocation.
/// @param source the file name used in messages.
/// @throws std::invalid_argument naming the source, the dataset's starting line, the line (or,
///         inside 58b binary data, the byte offset), the record and field, what was expected
///         and what was found: for input without any dataset, text outside datasets, a
///         malformed or out-of-range header field, an ordinate type other than 2/4/5/6, a 58b
///         header other than IEEE 754 with 11 ASCII lines, a byte count that does not match the
///         number of points, and data that end early, run past the announced points or are
///         not numbers.
Uff58File ParseUff58(const std::string& bytes, const std::string& source);

/// Writes the records as ASCII datasets 58 in the spec's formats (table at Uff58Record::y):
/// E13.5 (6 significant digits) for single precision and for the abscissa of uneven records,
/// E20.12 (13 significant digits) for double precision, x_min and dx in E13.5. Lines end in
/// LF; text fields are written as given (empty ones as blanks). For even records `x` is not
/// written (x_min and dx are); for uneven ones x_min and dx are written as given.
/// @throws std::invalid_argument naming the record (1-based) if the ordinate type is not
///         2/4/5/6, an uneven record's x and y differ in length, a real record has a non-zero
///         imaginary part, a value is not finite (the format has no spelling for it), a number
///         does not fit its field (e.g. a direction outside −999…9999 for I4), or a text field
///         is longer than its field (80, 10 or 20 bytes) or holds a line break.
std::string FormatUff58(const std::vector<Uff58Record>& records);

/// Assembles a p×m matrix from records of one function type: the outputs are the distinct
/// (response node, response direction) pairs and the inputs the distinct (reference node,
/// reference direction) pairs, each in order of first appearance; record (i, j) fills
/// response(k, i, j) at frequency x_k. All records must share one abscissa.
///
/// | FrfMatrix field     | taken from                                                          |
/// |---------------------|---------------------------------------------------------------------|
/// | function            | the function type (1, 2, 3, 4, 5, 6 or 9; see Uff58FunctionCode)   |
/// | grid (hz())         | x in Hz: unit "Hz", "", "NONE" as is, "kHz" ×1000, "rad/s" ÷2π;     |
/// |                     | for time responses x in s ("s", "", "NONE"; "ms" ×0.001) stored as  |
/// |                     | if it were Hz, so grid().hz() returns the times                      |
/// | outputs[i].name     | id4 when the records of each output agree on one id4 that is not   |
/// |                     | blank or "NONE" and the outputs' id4 differ; else the response     |
/// |                     | entity unless blank or "NONE"; else "<node>:<dir>" ("101:+Z",      |
/// |                     | "7:S" for scalar); a repeated name gets " (<node>:<dir>)" appended |
/// | inputs[j].name      | likewise from id5 and the reference entity                         |
/// | node, direction     | the response (reference) node and direction                        |
/// | outputs[i].unit     | the ordinate unit of the output's first record ("NONE" → "")       |
/// | inputs[j].unit      | the denominator unit of the input's first record ("NONE" → "")     |
///
/// Two records share an abscissa when they have as many points and each point agrees to
/// 1e-9 of the largest |x|.
///
/// FRF records (type 4) with coherence records (type 6) beside them, and nothing else, give the
/// matrix of the FRFs with `coherence` set: each pair's coherence record, matched by node and
/// direction, on the same abscissa; the coherence records must cover every pair.
/// @param source the file name used in messages.
/// @throws std::invalid_argument (naming the source and the records by index and line) if there
///         are no records, the function types differ (naming the first record of another type;
///         FRF with coherence excepted), the coherence does not cover every FRF pair or lies
///         outside [0, 1],
///         the type has no FrfMatrix counterpart, the abscissa unit is not one of the above, an
///         abscissa differs from the first record's (naming the first such record and point),
///         the abscissa is not finite, ≥ 0 and strictly increasing, a value is not finite, two
///         records hold the same (response, reference) pair, or a pair has no record (naming
///         it).
FrfMatrix AssembleFrfMatrix(const std::vector<Uff58Record>& records, const std::string& source);

/// The inverse of AssembleFrfMatrix: one complex double record (ordinate type 6) per (output,
/// input) entry, inputs outer and outputs inner, after `m.Validate()`.
///
/// | record field                   | written                                                  |
/// |--------------------------------|----------------------------------------------------------|
/// | id1                            | "<function> <output name> / <input name>"                |
/// | id2, id3                       | "NONE" (no date, so that output is reproducible)         |
/// | id4, id5                       | output name, input name (cut to 80 bytes)                |
/// | response/reference entity      | output/input name cut to 10 bytes, "NONE" when empty     |
/// | response/reference node, dir   | the channel's node and direction; when the outputs' (or  |
/// |                                | inputs') pairs are not distinct, node i+1 for channel i  |
/// | function_type                  | Uff58FunctionCode(m.function)                            |
/// | even, x_min, dx                | even when x_min + k·dx with x_min and dx in E13.5 gives  |
/// |                                | every grid point to 1e-9 of the largest; else uneven     |
/// |                                | (whose abscissa E13.5 keeps 6 significant digits; x_min  |
/// |                                | and dx are then 0)                                       |
/// | abscissa axis                  | type 18 "Frequency" "Hz" (type 17 "Time" "s" for time    |
/// |                                | responses)                                               |
/// | ordinate / denominator axis    | type 0, label the output/input name (20 bytes), unit the |
/// |                                | output/input unit or "NONE"                              |
///
/// Names are cut at UTF-8 character boundaries.
/// @throws std::invalid_argument as FrfMatrix::Validate().
std::vector<Uff58Record> FrfRecords(const FrfMatrix& m);

/// One line per dataset for `metabeam convert --info`: index, dataset line, function type,
/// response and reference (entity, node:direction), number of points, spacing (even with x_min
/// and dx, or uneven with the range of x), precision, real or complex, and the units; then one
/// line per note, prefixed "note: ".
std::string DescribeUff58(const Uff58File& f);

}  // namespace metabeam::io
