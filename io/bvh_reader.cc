#include "io/bvh_reader.h"

#include <strings.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "io/input_files.h"
#include "io/messages.h"
#include "io/text_util.h"

namespace skinfit {

namespace {

constexpr int kMaxJoints = 100000;

bool EqualsNoCase(std::string_view a, const char* b) {
  return a.size() == std::strlen(b) && strncasecmp(a.data(), b, a.size()) == 0;
}

bool ParseChannel(std::string_view s, BvhChannel* c) {
  static const struct {
    const char* name;
    BvhChannel channel;
  } kNames[] = {{"Xposition", BvhChannel::kXposition}, {"Yposition", BvhChannel::kYposition},
                {"Zposition", BvhChannel::kZposition}, {"Xrotation", BvhChannel::kXrotation},
                {"Yrotation", BvhChannel::kYrotation}, {"Zrotation", BvhChannel::kZrotation}};
  for (const auto& n : kNames) {
    if (EqualsNoCase(s, n.name)) {
      *c = n.channel;
      return true;
    }
  }
  return false;
}

// Walks the tokens of the HIERARCHY section, line by line.
class TokenCursor {
 public:
  TokenCursor(const std::vector<TextLine>& lines, const std::string& name) : lines_(lines), name_(name) { Load(0); }
  bool AtEnd() const { return line_ >= lines_.size(); }
  int line_number() const { return AtEnd() ? (lines_.empty() ? 1 : lines_.back().number) : lines_[line_].number; }
  size_t line_index() const { return line_; }
  std::string_view Peek() const { return AtEnd() ? std::string_view() : tokens_[tok_]; }
  std::string_view Next() {
    std::string_view t = Peek();
    if (!AtEnd() && ++tok_ >= tokens_.size()) Load(line_ + 1);
    return t;
  }
  // The remaining tokens of the current line joined by one space.
  std::string RestOfLine() {
    std::string s;
    const size_t l = line_;
    while (!AtEnd() && line_ == l) {
      if (!s.empty()) s += ' ';
      s += std::string(Next());
    }
    return s;
  }
  Status Error(const std::string& message) const { return ErrorAt(line_number(), message); }
  Status ErrorAt(int line, const std::string& message) const { return Status::BadInput(AtLine(name_, line, message)); }

 private:
  void Load(size_t from) {
    tok_ = 0;
    for (line_ = from; line_ < lines_.size(); ++line_) {
      tokens_ = SplitWhitespace(lines_[line_].text);
      if (!tokens_.empty()) return;
    }
  }
  const std::vector<TextLine>& lines_;
  const std::string& name_;
  size_t line_ = 0;
  size_t tok_ = 0;
  std::vector<std::string_view> tokens_;
};

Status ExpectToken(TokenCursor* c, const char* what) {
  if (c->AtEnd()) return c->Error(std::string("expected '") + what + "', found end of file");
  const int line = c->line_number();
  std::string_view t = c->Next();
  if (!EqualsNoCase(t, what)) {
    return c->ErrorAt(line, std::string("expected '") + what + "', found '" + std::string(t) + "'");
  }
  return Status::Ok();
}

Status ReadOffset(TokenCursor* c, Eigen::Vector3d* offset) {
  Status s = ExpectToken(c, "OFFSET");
  if (!s.ok()) return s;
  for (int i = 0; i < 3; ++i) {
    if (c->AtEnd()) return c->Error("OFFSET needs 3 numbers, found end of file");
    const int line = c->line_number();
    std::string_view t = c->Next();
    if (!ParseDouble(t, &(*offset)[i])) {
      return c->ErrorAt(line, "OFFSET value '" + std::string(t) + "' is not a number");
    }
  }
  return Status::Ok();
}

class HierarchyParser {
 public:
  HierarchyParser(TokenCursor* c, Bvh* bvh) : c_(c), bvh_(bvh) {}

  // Parses "NAME {...}" after ROOT or JOINT.
  Status ParseJoint(int parent, int depth) {
    if (depth > 1000) return c_->Error("hierarchy is nested too deeply");
    if (bvh_->skeleton.size() >= kMaxJoints) return c_->Error("too many joints");
    const int line = c_->line_number();
    std::string name = c_->RestOfLine();
    if (name.empty() || name == "{") return c_->Error("joint has no name");
    if (bvh_->skeleton.Find(name) >= 0) {
      return Status::BadInput(AtLine(bvh_->path, line, "duplicate joint name '" + name + "'"));
    }
    Status s = ExpectToken(c_, "{");
    if (!s.ok()) return s;
    Eigen::Vector3d offset;
    s = ReadOffset(c_, &offset);
    if (!s.ok()) return s;
    Trs rest;
    rest.translation = offset;
    const int j = bvh_->skeleton.AddJoint(name, parent, rest);
    bvh_->end_site.push_back(false);
    bvh_->channels.emplace_back();
    bvh_->first_channel.push_back(bvh_->channel_count);
    if (EqualsNoCase(c_->Peek(), "CHANNELS")) {
      c_->Next();
      int n = 0;
      const int count_line = c_->line_number();
      std::string_view t = c_->Next();
      if (!ParseInt(t, &n) || n < 0 || n > 6) {
        return c_->ErrorAt(count_line, "CHANNELS count '" + std::string(t) + "' is not 0 to 6");
      }
      for (int i = 0; i < n; ++i) {
        if (c_->AtEnd()) return c_->Error("CHANNELS lists fewer than " + std::to_string(n) + " channels");
        const int line = c_->line_number();
        t = c_->Next();
        BvhChannel ch;
        if (!ParseChannel(t, &ch)) {
          return c_->ErrorAt(line, "CHANNELS says " + std::to_string(n) + " channels for joint '" + name + "' but '" +
                                       std::string(t) + "' is not a channel name");
        }
        bvh_->channels[j].push_back(ch);
      }
      bvh_->channel_count += n;
    }
    while (true) {
      if (c_->AtEnd()) return c_->Error("missing '}' for joint '" + name + "'");
      std::string_view t = c_->Peek();
      if (t == "}") {
        c_->Next();
        return Status::Ok();
      }
      if (EqualsNoCase(t, "JOINT")) {
        c_->Next();
        s = ParseJoint(j, depth + 1);
        if (!s.ok()) return s;
      } else if (EqualsNoCase(t, "End")) {
        c_->Next();
        s = ExpectToken(c_, "Site");
        if (!s.ok()) return s;
        s = ParseEndSite(j);
        if (!s.ok()) return s;
      } else if (EqualsNoCase(t, "MOTION")) {
        return c_->Error("missing '}' for joint '" + name + "' before MOTION");
      } else {
        return c_->Error("unexpected '" + std::string(t) + "' in joint '" + name + "'");
      }
    }
  }

 private:
  Status ParseEndSite(int parent) {
    Status s = ExpectToken(c_, "{");
    if (!s.ok()) return s;
    Eigen::Vector3d offset;
    s = ReadOffset(c_, &offset);
    if (!s.ok()) return s;
    s = ExpectToken(c_, "}");
    if (!s.ok()) return s;
    std::string name = bvh_->skeleton.names[parent] + "_EndSite";
    for (int k = 2; bvh_->skeleton.Find(name) >= 0; ++k) {
      name = bvh_->skeleton.names[parent] + "_EndSite" + std::to_string(k);
    }
    Trs rest;
    rest.translation = offset;
    bvh_->skeleton.AddJoint(name, parent, rest, Eigen::Affine3d::Identity(), false);
    bvh_->end_site.push_back(true);
    bvh_->channels.emplace_back();
    bvh_->first_channel.push_back(bvh_->channel_count);
    return Status::Ok();
  }

  TokenCursor* c_;
  Bvh* bvh_;
};

// "Frames: 12" or "Frame Time: 0.03": the number after the label.
Status ParseHeaderNumber(const TextLine& line, const std::string& name, const char* label, double* value) {
  std::vector<std::string_view> tok = SplitWhitespace(line.text);
  // Accept "Frames:" "12", "Frame" "Time:" "0.03" and "Frames:12".
  std::string joined;
  for (std::string_view t : tok) joined += std::string(t) + " ";
  const std::string want(label);
  if (joined.size() < want.size() || strncasecmp(joined.data(), want.data(), want.size()) != 0) {
    return Status::BadInput(AtLine(name, line.number, "expected '" + want + "'"));
  }
  std::string rest = joined.substr(want.size());
  std::vector<std::string_view> num = SplitWhitespace(rest);
  if (num.size() != 1 || !ParseDouble(num[0], value)) {
    return Status::BadInput(AtLine(name, line.number, "'" + want + "' needs one number"));
  }
  return Status::Ok();
}

}  // namespace

Status ParseBvh(std::string_view text, const std::string& name, Bvh* bvh, Warnings* warnings) {
  *bvh = Bvh();
  bvh->path = name;
  if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF && static_cast<unsigned char>(text[1]) == 0xBB &&
      static_cast<unsigned char>(text[2]) == 0xBF) {
    text.remove_prefix(3);  // UTF-8 byte order mark
  }
  const std::vector<TextLine> lines = SplitLines(text);
  TokenCursor c(lines, name);
  Status s = ExpectToken(&c, "HIERARCHY");
  if (!s.ok()) return s;
  HierarchyParser parser(&c, bvh);
  while (!c.AtEnd() && EqualsNoCase(c.Peek(), "ROOT")) {
    c.Next();
    s = parser.ParseJoint(-1, 0);
    if (!s.ok()) return s;
  }
  if (bvh->skeleton.size() == 0) return c.Error("expected 'ROOT'");
  if (c.AtEnd()) return c.Error("missing MOTION section");
  if (!EqualsNoCase(c.Peek(), "MOTION")) {
    return c.Error("expected 'MOTION', found '" + std::string(c.Peek()) + "'");
  }
  // From here on the file is read line by line.
  size_t li = c.line_index() + 1;
  auto next_nonblank = [&]() {
    while (li < lines.size() && SplitWhitespace(lines[li].text).empty()) ++li;
    return li < lines.size();
  };
  const int last_line = lines.empty() ? 1 : lines.back().number;
  if (!next_nonblank()) return Status::BadInput(AtLine(name, last_line, "missing 'Frames:'"));
  double frames = 0;
  s = ParseHeaderNumber(lines[li], name, "Frames:", &frames);
  if (!s.ok()) return s;
  if (frames < 0 || frames != std::floor(frames) || frames > 1e9) {
    return Status::BadInput(AtLine(name, lines[li].number, "frame count is not a whole number"));
  }
  ++li;
  if (!next_nonblank()) return Status::BadInput(AtLine(name, last_line, "missing 'Frame Time:'"));
  s = ParseHeaderNumber(lines[li], name, "Frame Time:", &bvh->frame_time);
  if (!s.ok()) return s;
  if (!(bvh->frame_time > 0)) {
    return Status::BadInput(AtLine(name, lines[li].number, "frame time must be positive"));
  }
  ++li;
  const int f_count = static_cast<int>(frames);
  // A claimed count is believed only as far as the file has lines for it.
  if (static_cast<size_t>(f_count) > lines.size() - li) {
    return Status::BadInput(AtLine(name, last_line,
                                   "file declares " + std::to_string(f_count) + " frames but has only " +
                                       std::to_string(lines.size() - li) + " lines of motion"));
  }
  const int cc = bvh->channel_count;
  bvh->frame_count = f_count;
  bvh->motion.resize(static_cast<size_t>(f_count) * cc);
  int f = 0;
  for (; li < lines.size() && f < f_count; ++li) {
    std::vector<std::string_view> tok = SplitWhitespace(lines[li].text);
    if (tok.empty()) continue;
    if (static_cast<int>(tok.size()) != cc) {
      return Status::BadInput(AtLine(name, lines[li].number,
                                     "frame " + std::to_string(f) + " has " + std::to_string(tok.size()) +
                                         " numbers, expected " + std::to_string(cc)));
    }
    for (int k = 0; k < cc; ++k) {
      if (!ParseDouble(tok[k], &bvh->motion[static_cast<size_t>(f) * cc + k])) {
        return Status::BadInput(AtLine(
            name, lines[li].number, "frame " + std::to_string(f) + ": '" + std::string(tok[k]) + "' is not a number"));
      }
    }
    ++f;
  }
  if (f < f_count) {
    return Status::BadInput(
        AtLine(name, last_line, "file declares " + std::to_string(f_count) + " frames but has " + std::to_string(f)));
  }
  for (; li < lines.size(); ++li) {
    if (!SplitWhitespace(lines[li].text).empty()) {
      if (warnings) {
        warnings->push_back(AtLine(name, lines[li].number, "text after the last declared frame ignored"));
      }
      break;
    }
  }
  // Bind matrices: the inverse rest world transforms.
  std::vector<Eigen::Affine3d> global;
  ComputeGlobalTransforms(bvh->skeleton, RestPose(bvh->skeleton), &global);
  for (int j = 0; j < bvh->skeleton.size(); ++j) {
    bvh->skeleton.inverse_bind[j] = global[j].inverse();
  }
  return bvh->skeleton.Validate().WithPrefix(name);
}

Status ReadBvh(const std::string& path, Bvh* bvh, Warnings* warnings) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseBvh(text, path, bvh, warnings);
}

Pose Bvh::FramePose(int f) const {
  Pose pose = RestPose(skeleton);
  const double* row = motion.data() + static_cast<size_t>(f) * channel_count;
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  for (int j = 0; j < skeleton.size(); ++j) {
    const std::vector<BvhChannel>& chans = channels[j];
    if (chans.empty()) continue;
    const double* v = row + first_channel[j];
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    bool has_position = false;
    for (size_t i = 0; i < chans.size(); ++i) {
      switch (chans[i]) {
        case BvhChannel::kXposition:
          t.x() = v[i];
          has_position = true;
          break;
        case BvhChannel::kYposition:
          t.y() = v[i];
          has_position = true;
          break;
        case BvhChannel::kZposition:
          t.z() = v[i];
          has_position = true;
          break;
        case BvhChannel::kXrotation:
          q = q * Eigen::AngleAxisd(v[i] * kDeg, Eigen::Vector3d::UnitX());
          break;
        case BvhChannel::kYrotation:
          q = q * Eigen::AngleAxisd(v[i] * kDeg, Eigen::Vector3d::UnitY());
          break;
        case BvhChannel::kZrotation:
          q = q * Eigen::AngleAxisd(v[i] * kDeg, Eigen::Vector3d::UnitZ());
          break;
      }
    }
    pose.local[j].rotation = q.normalized();
    if (has_position) pose.local[j].translation = t;
  }
  return pose;
}

Status BvhFrameRange(const std::string& text, int frame_count, const std::string& where, std::vector<int>* frames) {
  const std::string whole = frame_count > 0 ? "0:" + std::to_string(frame_count - 1) : "none";
  auto fail = [&](const std::string& why) {
    return Status::BadInput(where + ": --frames '" + PrintableText(text) + "': " + why + " (ranges are FIRST:LAST[:STEP], " +
                            "0-based and inclusive; this file's frames are " + whole + ")");
  };
  std::vector<std::string> parts;
  size_t from = 0;
  for (;;) {
    const size_t colon = text.find(':', from);
    parts.push_back(text.substr(from, colon == std::string::npos ? std::string::npos : colon - from));
    if (colon == std::string::npos) break;
    from = colon + 1;
  }
  if (parts.size() > 3) return fail("expected at most two ':'");
  int first = 0, last = frame_count - 1, step = 1;
  if (parts.size() == 1) {
    if (!ParseInt(parts[0], &first)) return fail("expected a frame number or a range");
    last = first;
  } else {
    if (!parts[0].empty() && !ParseInt(parts[0], &first)) return fail("FIRST is not a whole number");
    if (!parts[1].empty() && !ParseInt(parts[1], &last)) return fail("LAST is not a whole number");
    if (parts.size() == 3 && !ParseInt(parts[2], &step)) return fail("STEP is not a whole number");
  }
  if (step < 1) return fail("STEP must be at least 1");
  if (first < 0) return fail("FIRST must be at least 0");
  if (last >= frame_count) {
    return fail("frame " + std::to_string(last) + " is past the last frame, " + std::to_string(frame_count - 1) +
                (last == frame_count ? " (a half-open end: write " + std::to_string(first) + ":" +
                                           std::to_string(frame_count - 1) + " for the frames up to the last)"
                                     : std::string()));
  }
  if (first > last) return fail("FIRST is after LAST");
  frames->clear();
  for (long long f = first; f <= last; f += step) frames->push_back(static_cast<int>(f));
  return Status::Ok();
}

}  // namespace skinfit
