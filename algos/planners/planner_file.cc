#include "algos/planners/planner_file.h"

#include <fmt/format.h>

#include <cctype>
#include <cstring>
#include <fstream>
#include <string_view>

#include "algos/planners/planner_kinds.h"
#include "core/binary_io.h"
#include "core/error.h"

namespace afb::planners {
namespace {

// The magic of AFTT files before one format held every kind (version 1).
constexpr char kOlderTtMagic[] = "AFBTTPLN";

// `bytes` with anything unprintable as '?', for a message of one line.
std::string Printable(std::string_view bytes) {
  std::string s(bytes);
  for (char& c : s)
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  return s;
}

// A planner file's magic and format version (its first 12 bytes): this format's, or an older
// layout's (planner_file.h); anything else is an afb::Error naming the file.
struct Frame {
  std::string magic;
  uint32_t version = 0;
};

Frame ReadFrame(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail("cannot read the planner file ({})", path);
  char head[12];
  in.read(head, sizeof(head));
  if (in.gcount() < std::streamsize(sizeof(head)))
    Fail("not a planner file: {} bytes, shorter than its header ({})", in.gcount(), path);
  Frame frame{std::string(head, 8), 0};
  std::memcpy(&frame.version, head + 8, sizeof(frame.version));
  if (frame.magic != kPlannerFileMagic && frame.magic != kOlderTtMagic)
    Fail("not a planner file: it starts with '{}', a planner file with '{}' ({})",
         Printable(frame.magic), kPlannerFileMagic, path);
  const uint32_t newest = frame.magic == kOlderTtMagic ? 1 : kPlannerFileVersion;
  if (frame.version < 1 || frame.version > newest)
    Fail(
        "planner file format version {} is not one this afbench reads (1 to {}); `afbench "
        "pretrain --force` makes the planner again ({})",
        frame.version, newest, path);
  return frame;
}

// The header's kind and task into *f; `r` then reads the kind's part. This format: kind, then
// task. The older layouts, in this one place (their kinds' parts are this format's): "AFBPLANR"
// version 1 held task, then kind; "AFBTTPLN" version 1 held the task of a tt planner.
void ReadKindAndTask(const Frame& frame, BinaryReader* r, PlannerFile* f) {
  if (frame.magic == kOlderTtMagic) {
    f->task = r->GetString();
    f->kind = "tt";
  } else if (frame.version == 1) {
    f->task = r->GetString();
    f->kind = r->GetString();
  } else {
    f->kind = r->GetString();
    f->task = r->GetString();
  }
}

}  // namespace

const AfdtPayload& PlannerFile::afdt() const {
  const AfdtPayload* p = std::get_if<AfdtPayload>(&payload);
  AFB_CHECK(p != nullptr);
  return *p;
}

const TtPayload& PlannerFile::tt() const {
  const TtPayload* p = std::get_if<TtPayload>(&payload);
  AFB_CHECK(p != nullptr);
  return *p;
}

void SavePlannerFile(const std::string& path, const PlannerFile& f) {
  const PlannerKind& kind = FindPlannerKind(f.kind);
  BinaryWriter w;
  w.PutString(f.kind);
  w.PutString(f.task);
  kind.write(f, &w);
  SaveBinaryFile(path, kPlannerFileMagic, kPlannerFileVersion, w.bytes());
}

PlannerFile LoadPlannerFile(const std::string& path, const std::string& kind) {
  const Frame frame = ReadFrame(path);
  const std::string payload = LoadBinaryFile(path, frame.magic, frame.version, "planner");
  BinaryReader r(payload, path);
  PlannerFile f;
  ReadKindAndTask(frame, &r, &f);
  const PlannerKind* file_kind = nullptr;
  for (const PlannerKind& k : PlannerKinds())
    if (k.name == f.kind) file_kind = &k;
  if (file_kind == nullptr)
    Fail("corrupt planner file: its kind '{}' is none of this afbench's ({})", Printable(f.kind),
         path);
  if (!kind.empty() && f.kind != kind)
    Fail("a {} planner file, not the {} planner asked for ({})", f.kind, kind, path);
  file_kind->read(&r, &f);
  if (r.Remaining() != 0)
    Fail("corrupt planner file: {} bytes after its checkpoints ({})", r.Remaining(), path);
  return f;
}

}  // namespace afb::planners
