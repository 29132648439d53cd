// The model-file loader: checks the header, the section table, the metadata and the tensors
// (models/FORMAT.md §2–5.2, §8), then hands graphs to graph_check.cc. Trusts nothing in the file.
#include <cstring>

#include "dodont/runtime.h"
#include "executor/op_plan.h"
#include "loader/graph_check.h"
#include "loader/message.h"
#include "loader/records.h"

namespace dodont {

using namespace format;
using detail::Fail;
using detail::range_inside;

namespace {

constexpr size_t kRecordBytes[kSectionKindCount] = {0,
                                                    0,
                                                    kTensorRecordBytes,
                                                    0,
                                                    kValueRecordBytes,
                                                    kOpRecordBytes,
                                                    kGraphRecordBytes,
                                                    kSelftestRecordBytes};

bool all_zero(const uint8_t* p, uint64_t n) {
  for (uint64_t i = 0; i < n; ++i) {
    if (p[i]) return false;
  }
  return true;
}

Status check_header(const uint8_t* data, size_t size, Error* err, const LoadOptions& options) {
  if (size < kHeaderBytes) {
    return Fail(err, Status::kTooSmall)
        .s("file is ")
        .u(size)
        .s(" bytes, a model file has at least 64");
  }
  if (reinterpret_cast<uintptr_t>(data) % 8 != 0) {
    return Fail(err, Status::kMisalignedBuffer)
        .s("the buffer holding the model is not 8-byte aligned");
  }
  if (std::memcmp(data, kMagic, 4) != 0) {
    return Fail(err, Status::kBadMagic).s("not a dodont model file (magic is not \"DDNT\")");
  }
  const uint16_t major = load_u16(data + header::kVersionMajor);
  if (major != kVersionMajor) {
    return Fail(err, Status::kUnsupportedVersion)
        .s("format version ")
        .u(major)
        .s(".")
        .u(load_u16(data + header::kVersionMinor))
        .s(" is not supported: this reader reads major version ")
        .u(kVersionMajor);
  }
  if (load_u32(data + header::kHeaderBytes) != kHeaderBytes) {
    return Fail(err, Status::kBadHeader)
        .s("header_bytes is ")
        .u(load_u32(data + header::kHeaderBytes))
        .s(" but must be 64");
  }
  if (load_u32(data + header::kFlags) != 0 || !all_zero(data + 48, 16)) {
    return Fail(err, Status::kBadHeader).s("header flags or reserved bytes are not zero");
  }
  const uint64_t file_bytes = load_u64(data + header::kFileBytes);
  if (file_bytes != size) {
    return Fail(err, Status::kSizeMismatch)
        .s("header says the file is ")
        .u(file_bytes)
        .s(" bytes but it is ")
        .u(size)
        .s(" (truncated or padded)");
  }
  if (options.verify_checksum) {
    const uint8_t zero[4] = {0, 0, 0, 0};
    uint32_t crc = crc32c(data, header::kCrc32c);
    crc = crc32c(zero, 4, crc);
    crc = crc32c(data + header::kCrc32c + 4, size - header::kCrc32c - 4, crc);
    const uint32_t stored = load_u32(data + header::kCrc32c);
    if (crc != stored) {
      return Fail(err, Status::kBadChecksum)
          .s("CRC-32C mismatch: header says ")
          .u(stored)
          .s(", contents give ")
          .u(crc)
          .s(" (the file is corrupt)");
    }
  }
  if (load_u64(data + header::kArenaBytes) > (uint64_t{1} << 32)) {
    return Fail(err, Status::kBadHeader)
        .s("arena_bytes ")
        .u(load_u64(data + header::kArenaBytes))
        .s(" exceeds 4 GiB");
  }
  return Status::kOk;
}

// An extent of the file claimed by the header, the table or a section.
struct Extent {
  uint64_t begin, end;
};

Status check_sections(const uint8_t* data, uint64_t size, Model* m, Error* err) {
  const uint32_t count = load_u32(data + header::kSectionCount);
  const uint64_t table = load_u64(data + header::kSectionTableOffset);
  if (count == 0 || count > kMaxSections) {
    return Fail(err, Status::kBadSectionTable)
        .s("section_count is ")
        .u(count)
        .s(" but must be in [1, ")
        .u(kMaxSections)
        .s("]");
  }
  if (table < kHeaderBytes || table % kSectionAlignment != 0 ||
      !range_inside(table, uint64_t{count} * kSectionEntryBytes, size)) {
    return Fail(err, Status::kBadSectionTable)
        .s("section table at offset ")
        .u(table)
        .s(" (")
        .u(count)
        .s(" entries) is misaligned or outside the file of ")
        .u(size)
        .s(" bytes");
  }
  Extent extents[kMaxSections + 2];
  uint32_t n = 0;
  extents[n++] = {0, kHeaderBytes};
  extents[n++] = {table, table + uint64_t{count} * kSectionEntryBytes};
  for (uint32_t i = 0; i < count; ++i) {
    const uint8_t* e = data + table + uint64_t{i} * kSectionEntryBytes;
    const uint32_t kind = load_u32(e + section_entry::kKind);
    const uint32_t flags = load_u32(e + section_entry::kFlags);
    const uint64_t offset = load_u64(e + section_entry::kOffset);
    const uint64_t bytes = load_u64(e + section_entry::kBytes);
    const uint64_t records = load_u64(e + section_entry::kCount);
    if (flags & ~kSectionFlagOptional) {
      return Fail(err, Status::kBadSection).s("section ").u(i).s(" has unknown flags ").u(flags);
    }
    const bool known = kind >= 1 && kind < kSectionKindCount;
    if (!known && !(flags & kSectionFlagOptional)) {
      return Fail(err, Status::kBadSection)
          .s("section ")
          .u(i)
          .s(" has unknown kind ")
          .u(kind)
          .s(" and is not optional (written by a newer major version?)");
    }
    const uint64_t align =
        kind == static_cast<uint32_t>(SectionKind::kData) ? kDataAlignment : kSectionAlignment;
    if (offset % align != 0 || !range_inside(offset, bytes, size)) {
      return Fail(err, Status::kBadSection)
          .s("section '")
          .s(section_name(kind))
          .s("' at offset ")
          .u(offset)
          .s(" + ")
          .u(bytes)
          .s(" is misaligned or exceeds file size ")
          .u(size);
    }
    for (uint32_t j = 0; j < n; ++j) {
      if (bytes && offset < extents[j].end && extents[j].begin < offset + bytes) {
        return Fail(err, Status::kBadSection)
            .s("section '")
            .s(section_name(kind))
            .s("' at offset ")
            .u(offset)
            .s(" overlaps the header, the table or another section");
      }
    }
    extents[n++] = {offset, offset + bytes};
    if (!known) continue;
    if (m->sections[kind]) {
      return Fail(err, Status::kBadSection)
          .s("section '")
          .s(section_name(kind))
          .s("' appears twice");
    }
    if (kRecordBytes[kind] && (records > UINT32_MAX || bytes != records * kRecordBytes[kind])) {
      return Fail(err, Status::kBadSection)
          .s("section '")
          .s(section_name(kind))
          .s("' is ")
          .u(bytes)
          .s(" bytes for ")
          .u(records)
          .s(" records of ")
          .u(kRecordBytes[kind]);
    }
    if (kind == static_cast<uint32_t>(SectionKind::kData) && records != 0) {
      return Fail(err, Status::kBadSection).s("data section count is ").u(records).s(", must be 0");
    }
    if (kind == static_cast<uint32_t>(SectionKind::kMetadata) && records > UINT32_MAX) {
      return Fail(err, Status::kBadSection).s("metadata count ").u(records).s(" is too large");
    }
    m->sections[kind] = data + offset;
    m->section_offsets[kind] = offset;
    m->section_bytes[kind] = bytes;
    const uint32_t c = static_cast<uint32_t>(records);
    switch (static_cast<SectionKind>(kind)) {
      case SectionKind::kMetadata:
        m->metadata_count = c;
        break;
      case SectionKind::kTensors:
        m->tensor_count = c;
        break;
      case SectionKind::kValues:
        m->value_count = c;
        break;
      case SectionKind::kOps:
        m->op_count = c;
        break;
      case SectionKind::kGraphs:
        m->graph_count = c;
        break;
      case SectionKind::kSelftest:
        m->selftest_count = c;
        break;
      case SectionKind::kData:
        break;
    }
  }
  constexpr SectionKind kRequired[] = {SectionKind::kMetadata, SectionKind::kTensors,
                                       SectionKind::kData};
  for (SectionKind kind : kRequired) {
    const uint32_t k = static_cast<uint32_t>(kind);
    if (!m->sections[k]) {
      return Fail(err, Status::kMissingSection)
          .s("required section '")
          .s(section_name(k))
          .s("' is missing");
    }
  }
  // bytes between extents are padding and must be zero
  for (uint32_t i = 1; i < n; ++i) {  // insertion sort by begin; n <= 66
    for (uint32_t j = i; j > 0 && extents[j].begin < extents[j - 1].begin; --j) {
      const Extent t = extents[j];
      extents[j] = extents[j - 1];
      extents[j - 1] = t;
    }
  }
  uint64_t at = 0;
  for (uint32_t i = 0; i <= n; ++i) {
    const uint64_t next = i < n ? extents[i].begin : size;
    if (next > at && !all_zero(data + at, next - at)) {
      return Fail(err, Status::kBadSection)
          .s("bytes ")
          .u(at)
          .s("..")
          .u(next)
          .s(" belong to no section and are not zero padding");
    }
    if (i < n && extents[i].end > at) at = extents[i].end;
  }
  // padding aligns the next section: after the last one there is none to align (§1)
  if (size - at >= kDataAlignment) {
    return Fail(err, Status::kBadSection)
        .s("")
        .u(size - at)
        .s(" bytes after the last section: not padding (the file ends with its last section)");
  }
  return Status::kOk;
}

// FORMAT.md §5.1: strings are UTF-8 (RFC 3629: no overlong forms, no surrogates, at most
// U+10FFFF) without NUL, so a host printing or comparing one never meets a cut or a forged name.
bool utf8_ok(const uint8_t* s, uint64_t n) {
  for (uint64_t i = 0; i < n;) {
    const uint8_t c = s[i];
    if (c == 0) return false;
    if (c < 0x80) {
      ++i;
      continue;
    }
    const uint32_t len = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 ? 2 : 0;
    if (len == 0 || c > 0xF4 || n - i < len) return false;
    uint32_t cp = c & (0x7F >> len);
    for (uint32_t k = 1; k < len; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (s[i + k] & 0x3F);
    }
    if ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF)) {
      return false;
    }
    i += len;
  }
  return true;
}

bool key_char_ok(uint8_t c) {
  return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.';
}

Status check_metadata(const Model& m, Error* err) {
  const uint8_t* p = m.sections[static_cast<uint32_t>(SectionKind::kMetadata)];
  uint64_t remaining = m.section_bytes[static_cast<uint32_t>(SectionKind::kMetadata)];
  const uint8_t* prev_key = nullptr;
  uint32_t prev_bytes = 0;
  for (uint32_t i = 0; i < m.metadata_count; ++i) {
    MetaView v{};
    uint64_t bytes = 0;
    if (!meta_decode(p, remaining, &v, &bytes)) {
      return Fail(err, Status::kBadMetadata)
          .s("metadata entry ")
          .u(i)
          .s(" is truncated or has an unknown type");
    }
    if (v.key_bytes == 0 || v.key_bytes > kMaxKeyBytes) {
      return Fail(err, Status::kBadMetadata)
          .s("metadata entry ")
          .u(i)
          .s(": key length ")
          .u(v.key_bytes)
          .s(" must be in [1, 255]");
    }
    for (uint32_t c = 0; c < v.key_bytes; ++c) {
      if (!key_char_ok(v.key[c])) {
        return Fail(err, Status::kBadMetadata)
            .s("metadata key '")
            .name(v.key, v.key_bytes)
            .s("' has a character outside [a-z0-9_.]");
      }
    }
    if (prev_key) {  // keys strictly increasing: sorted, no duplicates
      const uint32_t common = prev_bytes < v.key_bytes ? prev_bytes : v.key_bytes;
      const int c = std::memcmp(prev_key, v.key, common);
      if (c > 0 || (c == 0 && prev_bytes >= v.key_bytes)) {
        return Fail(err, Status::kBadMetadata)
            .s("metadata key '")
            .name(v.key, v.key_bytes)
            .s("' is duplicated or out of sorted order");
      }
    }
    const bool is_string = v.type == static_cast<uint32_t>(MetaType::kString);
    if (is_string && v.count > kMaxStringBytes) {
      return Fail(err, Status::kBadMetadata)
          .s("metadata '")
          .name(v.key, v.key_bytes)
          .s("': string of ")
          .u(v.count)
          .s(" bytes exceeds 65535");
    }
    if (v.type == static_cast<uint32_t>(MetaType::kArray) &&
        (v.count > kMaxArrayCount || v.array_type == 0 ||
         v.array_type >= static_cast<uint32_t>(MetaType::kArray))) {
      return Fail(err, Status::kBadMetadata)
          .s("metadata '")
          .name(v.key, v.key_bytes)
          .s("': array of type ")
          .u(v.array_type)
          .s(" and count ")
          .u(v.count)
          .s(" not allowed");
    }
    bool text_ok = !is_string || utf8_ok(v.value, v.count);
    if (v.type == static_cast<uint32_t>(MetaType::kArray) &&
        v.array_type == static_cast<uint32_t>(MetaType::kString)) {
      const uint8_t* e = v.value;  // elements: u32 length, then the bytes (decoded above)
      for (uint32_t k = 0; k < v.count && text_ok; ++k) {
        const uint32_t len = load_u32(e);
        text_ok = utf8_ok(e + 4, len);
        e += 4 + uint64_t{len};
      }
    }
    if (!text_ok) {
      return Fail(err, Status::kBadMetadata)
          .s("metadata '")
          .name(v.key, v.key_bytes)
          .s("': a string holds a NUL or is not UTF-8");
    }
    prev_key = v.key;
    prev_bytes = v.key_bytes;
    p += bytes;
    remaining -= bytes;
  }
  if (remaining != 0) {
    return Fail(err, Status::kBadMetadata)
        .s("metadata section has ")
        .u(remaining)
        .s(" bytes after its ")
        .u(m.metadata_count)
        .s(" entries");
  }
  return Status::kOk;
}

Status check_tensors(const Model& m, Error* err) {
  const uint8_t* base = m.sections[static_cast<uint32_t>(SectionKind::kTensors)];
  const uint64_t data_bytes = m.section_bytes[static_cast<uint32_t>(SectionKind::kData)];
  uint64_t data_end = 0;  // end of the previous tensor's data
  for (uint32_t i = 0; i < m.tensor_count; ++i) {
    const uint8_t* r = base + uint64_t{i} * kTensorRecordBytes;
    // name: 1..63 printable bytes, then NULs only
    if (!name_field_ok(r, kTensorNameBytes)) {
      return Fail(err, Status::kBadTensor)
          .s("tensor ")
          .u(i)
          .s(": name must be 1..63 printable bytes (no spaces) followed by NUL padding");
    }
    const size_t len = kTensorNameBytes;  // for messages; name() stops at the NUL
    if (i > 0) {
      const uint8_t* prev = r - kTensorRecordBytes;
      if (std::strncmp(reinterpret_cast<const char*>(prev), reinterpret_cast<const char*>(r),
                       kTensorNameBytes) >= 0) {
        return Fail(err, Status::kBadTensor)
            .s("tensor '")
            .name(r, len)
            .s("' is duplicated or out of sorted order");
      }
    }
    const uint32_t dtype = load_u32(r + tensor_record::kDtype);
    const uint32_t rank = load_u32(r + tensor_record::kRank);
    if (dtype_size(dtype) == 0) {
      return Fail(err, Status::kBadTensor)
          .s("tensor '")
          .name(r, len)
          .s("': unknown dtype ")
          .u(dtype);
    }
    if (rank < 1 || rank > 4) {
      return Fail(err, Status::kBadTensor)
          .s("tensor '")
          .name(r, len)
          .s("': rank ")
          .u(rank)
          .s(" must be in [1, 4]");
    }
    if (dtype == static_cast<uint32_t>(DType::kS8Blocked)) {
      // a 1.1 reader refuses the dtype as unknown, so a file holding it must say 1.2
      if (rank != 2 || m.version_minor < kVersionMinorBlocked) {
        return Fail(err, Status::kBadTensor)
            .s("tensor '")
            .name(r, len)
            .s("': s8_blocked weights are rank 2 [N, K] and need format version 1.2, the file "
               "says 1.")
            .u(m.version_minor);
      }
    }
    uint64_t elements = 1;
    uint32_t dims[4];
    for (uint32_t d = 0; d < 4; ++d) {
      const uint32_t dim = load_u32(r + tensor_record::kDims + 4 * d);
      dims[d] = dim;
      if (d < rank ? dim == 0 : dim != 0) {
        return Fail(err, Status::kBadTensor)
            .s("tensor '")
            .name(r, len)
            .s("': dim ")
            .u(d)
            .s(" is ")
            .u(dim)
            .s(d < rank ? ", must be >= 1" : ", must be 0 beyond the rank");
      }
      if (d < rank) elements *= dim;  // <= 2^32 per step checked below keeps this exact
      if (elements > kMaxTensorElements) {
        return Fail(err, Status::kBadTensor)
            .s("tensor '")
            .name(r, len)
            .s("': more than 2^32 elements");
      }
    }
    const uint64_t offset = load_u64(r + tensor_record::kDataOffset);
    const uint64_t bytes = tensor_bytes(dtype, elements, dims);
    if (offset % kDataAlignment != 0 || offset < data_end ||
        !range_inside(offset, bytes, data_bytes)) {
      return Fail(err, Status::kBadTensor)
          .s("tensor '")
          .name(r, len)
          .s("': data at ")
          .u(offset)
          .s(" + ")
          .u(bytes)
          .s(" is misaligned, overlaps the previous tensor or exceeds the data section of ")
          .u(data_bytes)
          .s(" bytes");
    }
    data_end = offset + bytes;
  }
  return Status::kOk;
}

}  // namespace

const char* status_name(Status s) {
  switch (s) {
    case Status::kOk:
      return "ok";
    case Status::kTooSmall:
      return "too_small";
    case Status::kBadMagic:
      return "bad_magic";
    case Status::kUnsupportedVersion:
      return "unsupported_version";
    case Status::kBadHeader:
      return "bad_header";
    case Status::kSizeMismatch:
      return "size_mismatch";
    case Status::kBadChecksum:
      return "bad_checksum";
    case Status::kBadSectionTable:
      return "bad_section_table";
    case Status::kBadSection:
      return "bad_section";
    case Status::kMissingSection:
      return "missing_section";
    case Status::kBadMetadata:
      return "bad_metadata";
    case Status::kBadTensor:
      return "bad_tensor";
    case Status::kBadValue:
      return "bad_value";
    case Status::kBadOp:
      return "bad_op";
    case Status::kBadGraph:
      return "bad_graph";
    case Status::kBadQuantization:
      return "bad_quantization";
    case Status::kAccumulatorOverflow:
      return "accumulator_overflow";
    case Status::kBadArenaPlan:
      return "bad_arena_plan";
    case Status::kBadSelftest:
      return "bad_selftest";
    case Status::kMisalignedBuffer:
      return "misaligned_buffer";
    case Status::kNotFound:
      return "not_found";
    case Status::kFloatGraph:
      return "float_graph";
    case Status::kArenaTooSmall:
      return "arena_too_small";
    case Status::kSelftestMismatch:
      return "selftest_mismatch";
  }
  return "?";
}

Status model_load(const uint8_t* data, size_t size, Model* out, Error* err,
                  const LoadOptions& options) {
  if (err) err->message[0] = '\0';
  if (!out) return Fail(err, Status::kNotFound).s("no Model to fill");
  *out = Model{};
  if (!data) return Fail(err, Status::kTooSmall).s("no model bytes");
  Model m{};
  Status s = check_header(data, size, err, options);
  if (s != Status::kOk) return s;
  m.file = data;
  m.file_bytes = size;
  m.version_major = load_u16(data + header::kVersionMajor);
  m.version_minor = load_u16(data + header::kVersionMinor);
  m.activation_bytes = load_u64(data + header::kArenaBytes);
  if ((s = check_sections(data, size, &m, err)) != Status::kOk) return s;
  if ((s = check_metadata(m, err)) != Status::kOk) return s;
  if ((s = check_tensors(m, err)) != Status::kOk) return s;
  if ((s = check_graphs(m, err)) != Status::kOk) return s;
  m.arena_bytes = executor_arena_bytes(m.activation_bytes, planned_op_count(m));
  *out = m;
  return Status::kOk;
}

}  // namespace dodont
