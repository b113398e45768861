// The HDF5 part of a MAT v7.3 file, checked before matio reads it (io/internal/mat5_check.h).
//
// matio reads a v7.3 variable with H5Dread, and HDF5 sizes its buffers from the file: the
// datatype of a dataset or an attribute says how many bytes one element has, the dataspace how
// many elements there are. A corrupted datatype message can claim 4 GiB for one element, and HDF5
// then allocates that much for the conversion buffer before it finds out that the data is not
// there. Every object the file can reach, through its links and through the object references
// of cell arrays, is checked here first: a dataset's or attribute's elements must be of a size a
// MAT file writes, and their total must fit in what the file can hold.

#include <fmt/format.h>
#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/internal/mat5_check.h"
#include "io/internal/text.h"

namespace metabeam::io::internal {
namespace {

// The largest element MATLAB writes into a dataset is a complex double (a compound of two
// doubles, 16 bytes); object references are 8. Attributes hold class names and field names:
// short fixed-length strings, or variable-length ones (a 16-byte handle per element).
constexpr size_t kMaxElementBytes = 64;
constexpr size_t kMaxAttributeElementBytes = 4096;
// Real files have a few dozen variables; a cell of names has one dataset per name.
constexpr size_t kMaxObjects = 100000;
constexpr size_t kMaxAttributesPerObject = 64;

// An HDF5 identifier closed on scope exit.
class Id {
 public:
  Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Id() {
    if (id_ >= 0) close_(id_);
  }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints its error stack to stderr by default; a refused file has its own message.
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

class Hdf5Checker {
 public:
  Hdf5Checker(const std::string& path, size_t max_bytes) : path_(path), max_bytes_(max_bytes) {}

  void CheckFile() {
    const Id file(H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) Fail("HDF5 cannot open it");
    const Id root(H5Oopen(file.get(), "/", H5P_DEFAULT), H5Oclose);
    if (!root.ok()) Fail("HDF5 cannot open its root group");
    CheckObject(root.get(), "/");
    // Every object linked from the root, then the ones only references reach.
    if (H5Ovisit2(root.get(), H5_INDEX_NAME, H5_ITER_NATIVE, &Hdf5Checker::Visit, this,
                  H5O_INFO_BASIC) < 0) {
      Fail(failure_.empty() ? "HDF5 cannot list its objects" : failure_);
    }
    if (!failure_.empty()) Fail(failure_);
    while (!references_.empty()) {
      const hobj_ref_t ref = references_.back();
      references_.pop_back();
      const Id obj(H5Rdereference2(root.get(), H5P_DEFAULT, H5R_OBJECT, &ref), H5Oclose);
      // A dangling reference is matio's to refuse when (if) the variable is read.
      if (!obj.ok()) continue;
      CheckObject(obj.get(), "a referenced object");
      if (!failure_.empty()) Fail(failure_);
    }
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::invalid_argument(Printable(fmt::format(
        "ReadFrfMat(): the HDF5 part of the MAT v7.3 file '{}' is corrupted: {}.", path_, what)));
  }

  static herr_t Visit(hid_t parent, const char* name, const H5O_info_t* /*info*/, void* self) {
    auto* c = static_cast<Hdf5Checker*>(self);
    if (name == nullptr || (name[0] == '.' && name[1] == '\0')) return 0;  // the root itself
    const Id obj(H5Oopen(parent, name, H5P_DEFAULT), H5Oclose);
    if (!obj.ok()) return 0;  // a broken link; matio refuses it if it is read
    c->CheckObject(obj.get(), name);
    return c->failure_.empty() ? 0 : -1;
  }

  static herr_t Attribute(hid_t obj, const char* name, const H5A_info_t* /*info*/, void* self) {
    auto* c = static_cast<Hdf5Checker*>(self);
    const Id attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) return 0;
    const Id type(H5Aget_type(attr.get()), H5Tclose);
    const Id space(H5Aget_space(attr.get()), H5Sclose);
    c->CheckExtent(type.get(), space.get(), kMaxAttributeElementBytes,
                   fmt::format("attribute '{}' of '{}'", Shown(name), Shown(c->attribute_owner_)));
    return c->failure_.empty() ? 0 : -1;
  }

  // Records the first failure in failure_ (HDF5's iteration callbacks cannot throw).
  void CheckObject(hid_t obj, const std::string& name) {
    H5O_info_t info;
    if (H5Oget_info2(obj, &info, H5O_INFO_BASIC | H5O_INFO_NUM_ATTRS) < 0) return;
    if (!seen_.insert(info.addr).second) return;
    if (seen_.size() > kMaxObjects) {
      failure_ = fmt::format("it links more than {} objects", kMaxObjects);
      return;
    }
    if (info.num_attrs > kMaxAttributesPerObject) {
      failure_ = fmt::format("object '{}' has {} attributes", Shown(name), info.num_attrs);
      return;
    }
    attribute_owner_ = name;
    hsize_t next = 0;
    if (info.num_attrs > 0 &&
        H5Aiterate2(obj, H5_INDEX_NAME, H5_ITER_NATIVE, &next, &Hdf5Checker::Attribute, this) < 0 &&
        failure_.empty()) {
      return;  // unreadable attributes: matio refuses the variable if it reads it
    }
    if (info.type != H5O_TYPE_DATASET || !failure_.empty()) return;
    const Id type(H5Dget_type(obj), H5Tclose);
    const Id space(H5Dget_space(obj), H5Sclose);
    const hssize_t n = CheckExtent(type.get(), space.get(), kMaxElementBytes,
                                   fmt::format("dataset '{}'", Shown(name)));
    if (n <= 0 || !failure_.empty()) return;
    // The cells of a cell array are datasets that object references point to.
    if (H5Tget_class(type.get()) == H5T_REFERENCE && H5Tequal(type.get(), H5T_STD_REF_OBJ) > 0) {
      std::vector<hobj_ref_t> refs(static_cast<size_t>(n));
      if (H5Dread(obj, H5T_STD_REF_OBJ, H5S_ALL, H5S_ALL, H5P_DEFAULT, refs.data()) < 0) return;
      for (const hobj_ref_t r : refs) {
        if (references_.size() >= kMaxObjects) {
          failure_ = fmt::format("it holds more than {} object references", kMaxObjects);
          return;
        }
        references_.push_back(r);
      }
    }
  }

  // The number of elements of a dataset or attribute, or -1 if HDF5 cannot tell (matio then
  // fails on it by itself); records a failure if the element size or the total is impossible.
  hssize_t CheckExtent(hid_t type, hid_t space, size_t max_element, const std::string& what) {
    if (type < 0 || space < 0) return -1;
    const size_t element = H5Tget_size(type);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    if (n < 0) return -1;
    if (element > max_element) {
      failure_ = fmt::format("{} has elements of {} bytes (at most {} are expected)", what, element,
                             max_element);
      return -1;
    }
    const auto count = static_cast<uint64_t>(n);
    if (element != 0 && count > max_bytes_ / element) {
      failure_ = fmt::format("{} claims {} elements of {} bytes, more than the file can hold", what,
                             count, element);
      return -1;
    }
    return n;
  }

  std::string path_;
  size_t max_bytes_;
  std::set<haddr_t> seen_;
  std::vector<hobj_ref_t> references_;
  std::string attribute_owner_;
  std::string failure_;
};

}  // namespace

void CheckHdf5Part(const std::string& path, size_t max_variable_bytes) {
  const QuietErrors quiet;
  Hdf5Checker(path, max_variable_bytes).CheckFile();
}

}  // namespace metabeam::io::internal
