#!/usr/bin/python3
"""Writes the hand-made part of the seed corpora: the UFF sample files of tests/data/uff cut
down to a few dozen points (header counts adjusted so that they stay valid), the example
project and plant files, and edge cases of each format. Usage: make_seeds.py SOURCE_DIR CORPUS.
The generated part (the library's own writers) comes from the fuzz_make_seeds program."""

import pathlib
import shutil
import sys


def write(path: pathlib.Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data if isinstance(data, bytes) else data.encode())


def cut_ascii(lines: list, points: int, values_per_point: int) -> bytes:
    """A dataset 58 of 13 header lines with its record-7 point count set to `points` and only
    the data lines that hold them (6 values per line)."""
    header = lines[:13]
    count = header[8].split()[1]
    header[8] = header[8].replace(count, b"%*d" % (len(count), points), 1)
    values = points * values_per_point
    data = lines[13:13 + (values + 5) // 6]
    return b"\n".join(header + data + [b"    -1", b""])


def main() -> None:
    source = pathlib.Path(sys.argv[1])
    corpus = pathlib.Path(sys.argv[2])
    uff = source / "tests" / "data" / "uff"

    # ASCII 58: the time response (real, even) and the PSD (complex, uneven: x, re, im).
    lines = (uff / "Sample_UFF58_ascii.uff").read_bytes().split(b"\n")
    write(corpus / "uff58" / "sample_time_60.uff", cut_ascii(lines, 60, 1))
    lines = (uff / "sample_dataset58_psd.uff").read_bytes().split(b"\n")
    write(corpus / "uff58" / "sample_psd_20.uff", cut_ascii(lines, 20, 3))
    crlf = cut_ascii(lines, 4, 3).replace(b"\n", b"\r\n")
    write(corpus / "uff58" / "edge_crlf_bom.uff", b"\xef\xbb\xbf" + crlf)
    write(corpus / "uff58" / "edge_other_dataset.uff",
          b"    -1\n   151\nmodel\n    -1\n" + cut_ascii(lines, 2, 3))

    # Binary 58b: 64 little-endian floats, byte count and point count adjusted.
    raw = (uff / "Sample_UFF58b_bin.uff").read_bytes()
    pos = 0
    for _ in range(13):
        pos = raw.index(b"\n", pos) + 1
    header = raw[:pos].split(b"\r\n")
    points = 64
    header[1] = header[1].replace(b"317168", b"%6d" % (4 * points))
    header[8] = header[8].replace(b"79292", b"%5d" % points)
    cut = b"\r\n".join(header) + raw[pos:pos + 4 * points] + b"    -1\r\n"
    write(corpus / "uff58b" / "sample_time_64.uff", cut)
    write(corpus / "uff58b" / "edge_two_datasets.uff", cut + cut)
    write(corpus / "uff58b" / "edge_unclosed.uff", cut[:-len(b"    -1\r\n")])

    # Projects and plants from examples/, and a few edge cases.
    examples = source / "examples"
    (corpus / "project").mkdir(parents=True, exist_ok=True)
    shutil.copy(examples / "seed.toml", corpus / "project" / "seed.toml")
    shutil.copy(examples / "ideal_plant_file.toml", corpus / "project" / "ideal_plant_file.toml")
    write(corpus / "project" / "edge_empty.toml", "")
    write(corpus / "project" / "edge_plant_only.toml", '[plant]\nfile = "p.json"\n')
    write(corpus / "project" / "edge_analysis.toml",
          '[plant]\nfile = "p.json"\n[analysis]\nf_start_hz = 1e-300\nf_stop_hz = 1e308\n'
          'points = 2\nspacing = "linear"\ntargets_hz = [1e308, 5e-324]\n')
    (corpus / "plant_json").mkdir(parents=True, exist_ok=True)
    shutil.copy(examples / "ideal_plant.json", corpus / "plant_json" / "ideal_plant.json")
    write(corpus / "plant_json" / "edge_static_gain.json",
          '{"format": "metabeam.statespace/1", "A": [], "B": [], "C": [], "D": [[1]]}')
    write(corpus / "plant_json" / "edge_one_state.json",
          '{"format": "metabeam.statespace/1", "A": [[-1e300]], "B": [[1]], "C": [[1]], '
          '"D": [[0]], "inputs": ["u"], "outputs": ["y"]}')
    write(corpus / "plant_json" / "edge_nesting.json", "[" * 200 + "]" * 200)

    # FRF CSV edge cases: comments, CRLF, a BOM, blanks.
    write(corpus / "frf_csv" / "edge_bom_crlf.csv",
          "\ufeff f_hz , re(y1/u1) ,im(y1/u1)\r\n1,2,3\r\n\r\n2, 3 ,-4e-310\r\n")
    write(corpus / "frf_csv" / "edge_one_row.csv", "f_hz,re(y/u),im(y/u)\n0,0,0")


if __name__ == "__main__":
    main()
