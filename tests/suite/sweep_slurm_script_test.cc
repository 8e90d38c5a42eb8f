// The Slurm backend's scripts as sbatch and bash read them (dry runs, no sbatch needed): a
// sweep folder with a space, quotes, `#`, `$` and `%` in its path comes through both whole; a
// control character in anything that reaches an #SBATCH line is refused in one line, from the
// flags or from a hand-edited sweep.json; so is a cell folder of sweep.json outside the sweep.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "tests/run_command.h"
#include "tests/suite/run_sandbox.h"

namespace {

namespace fs = std::filesystem;
using Result = afb::testing_util::CommandResult;
using afb::testing_util::Sandbox;

using afb::testing_util::Has;
using afb::testing_util::OneLine;

// One word for the shell that runs the afbench command line (popen's /bin/sh): single-quoted,
// a ' inside as '\''. A newline inside the quotes is a newline in the argument.
std::string Sh(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// A path as the literal start of an --output filename pattern (% is Slurm's escape there).
std::string Pattern(const std::string& path) {
  std::string out;
  for (char c : path) out += c == '%' ? std::string("%%") : std::string(1, c);
  return out;
}

// The words sbatch reads from a script's #SBATCH lines, as its parser (src/sbatch/opt.c,
// _get_argument) splits them: at spaces outside quotes; ' or " quote; \ escapes the next
// character (not inside '...'); an unquoted # ends the line. Options are read up to the first
// line that is not a comment.
std::vector<std::string> SbatchWords(const std::string& script) {
  std::vector<std::string> words;
  std::istringstream in(script);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("#SBATCH", 0) != 0) {
      if (line.empty() || line[0] == '#') continue;
      break;
    }
    std::string word;
    bool in_word = false, escape = false;
    char quote = 0;
    for (size_t i = 7; i < line.size(); ++i) {
      const char c = line[i];
      if (escape) {
        word += c;
        escape = false;
      } else if (c == '\\' && quote != '\'') {
        escape = in_word = true;
      } else if (quote) {
        if (c == quote) quote = 0;  // the closing quote; the word goes on
        if (quote) word += c;
      } else if (c == '"' || c == '\'') {
        quote = c;
        in_word = true;
      } else if (c == '#') {
        break;
      } else if (c == ' ' || c == '\t') {
        if (in_word) words.push_back(word);
        word.clear();
        in_word = false;
      } else {
        word += c;
        in_word = true;
      }
    }
    EXPECT_EQ(quote, 0) << "sbatch: unmatched quote in " << line;
    if (in_word) words.push_back(word);
  }
  return words;
}

bool HasWord(const std::vector<std::string>& words, const std::string& word) {
  for (const std::string& w : words)
    if (w == word) return true;
  return false;
}

std::string Words(const std::vector<std::string>& words) {
  std::string s;
  for (const std::string& w : words) s += "[" + w + "] ";
  return s;
}

// The arguments bash gives the script's `exec` (overridden to print them, one [arg] a line).
Result ExecArguments(const std::string& script) {
  return afb::testing_util::RunCommand(
      "env SLURM_ARRAY_TASK_ID=3 bash -c 'exec() { printf \"[%s]\\n\" \"$@\"; }; source \"$0\"' " +
      Sh(script));
}

nlohmann::json ReadJson(const std::string& path) {
  return nlohmann::json::parse(afb::ReadFile(path));
}

void WriteJson(const std::string& path, const nlohmann::json& j) {
  afb::WriteFileAtomic(path, j.dump(2) + "\n");
}

constexpr const char* kDry =
    "sweep --backend slurm --dry-run --tasks maze2d-umaze --preset smoke --steps 1000 ";

TEST(SweepSlurmScriptTest, OddSweepFolderAndNameSurviveSbatchAndBash) {
  const Sandbox box("sweep_slurm_odd");
  // a space, a single quote, #, $ and % (a double quote cannot go into an #SBATCH value)
  const std::string dir = box.Out() + "/it's a #1 $HOME 50%a sweep";
  const std::string name = "my #1 $weep";
  const Result r = afb::testing_util::RunCommand(
      box.Env() + AFB_BINARY + " " + kDry + "--methods sac,af-guide --seeds 0 --partition p1 " +
      "--time 00:10:00 --name " + Sh(name) + " --out " + Sh(dir));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "sbatch --parsable " + Sh(dir + "/slurm/pretrain.sbatch") + "\n"))
      << r.out;
  EXPECT_TRUE(Has(r.out, "--kill-on-invalid-dep=yes " + Sh(dir + "/slurm/cells.sbatch") + "\n"))
      << r.out;

  struct Script {
    std::string file, kind, log;
    std::vector<std::string> argv;  // after the afbench binary, as bash passes them
  };
  const std::vector<Script> scripts = {
      {"pretrain.sbatch",
       "pretrain",
       "pretrain-%a.out",
       {"sweep", "pretrain", dir, "--index", "3"}},
      {"cells.sbatch", "cells", "cell-%a.out", {"sweep", "cell", dir, "--index", "3"}},
      {"report.sbatch",
       "report",
       "report.out",
       {"report", dir, "--out", dir + "/report", "--title", "afbench sweep " + name}}};
  for (const Script& s : scripts) {
    const std::string path = dir + "/slurm/" + s.file;
    const std::string text = afb::ReadFile(path);
    // as written: double-quoted where sbatch would split the value or drop it as a comment
    EXPECT_TRUE(Has(text, "#SBATCH --output=\"" + Pattern(dir) + "/logs/" + s.log + "\"\n"))
        << text;
    EXPECT_TRUE(Has(text, "#SBATCH --job-name=\"afb-" + s.kind + "-" + name + "\"\n")) << text;
    EXPECT_TRUE(Has(text, "#SBATCH --partition=p1\n")) << text;
    // as sbatch reads it: each value whole
    const std::vector<std::string> words = SbatchWords(text);
    for (const std::string& w :
         {"--output=" + Pattern(dir) + "/logs/" + s.log, "--job-name=afb-" + s.kind + "-" + name,
          std::string("--partition=p1"), std::string("--time=00:10:00"),
          std::string("--open-mode=append")})
      EXPECT_TRUE(HasWord(words, w)) << s.file << ": no " << w << " in " << Words(words);
    // as bash reads it: valid, and the command gets the folder as one argument
    const Result syntax = afb::testing_util::RunCommand("bash -n " + Sh(path));
    EXPECT_EQ(syntax.code, 0) << s.file << ": " << syntax.out << "\n" << text;
    const Result exec = ExecArguments(path);
    ASSERT_EQ(exec.code, 0) << exec.out;
    std::string expect;
    for (const std::string& a : s.argv) expect += "[" + a + "]\n";
    EXPECT_TRUE(Has(exec.out, "]\n" + expect)) << s.file << ":\n" << exec.out << "\n" << text;
  }

  // resubmit reads the folder from sweep.json and writes the same scripts again
  const std::string cells = afb::ReadFile(dir + "/slurm/cells.sbatch");
  const Result again = box.Cli("sweep resubmit " + Sh(dir) + " --dry-run");
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_EQ(afb::ReadFile(dir + "/slurm/cells.sbatch"), cells);
}

TEST(SweepSlurmScriptTest, ControlCharactersInSlurmFlagsAreRefusedInOneLine) {
  const Sandbox box("sweep_slurm_ctl");
  const std::string out = box.Out() + "/sweep";
  const std::string why =
      " has a newline or control character (only printable text can go into "
      "an #SBATCH line)\n";
  struct Case {
    std::string flags, error;
  };
  std::vector<Case> cases;
  for (const std::string flag : {"--partition", "--time", "--mem", "--name"}) {
    cases.push_back({flag + " " + Sh("a\nb") + " --out " + Sh(out), flag + why});
    cases.push_back({flag + " " + Sh("a\rb") + " --out " + Sh(out), flag + why});
  }
  cases.push_back({"--partition " + Sh("p\x1b[1m") + " --out " + Sh(out), "--partition" + why});
  cases.push_back({"--mem " + Sh("4G\t") + " --out " + Sh(out), "--mem" + why});
  cases.push_back({"--out " + Sh(out + "\nx"), "--out" + why});
  cases.push_back({"--out " + Sh(out + "\r"), "--out" + why});
  // a double quote would end the double-quoted value; a backslash is sbatch's escape
  cases.push_back({"--name " + Sh("a\"b") + " --out " + Sh(out),
                   "--name has a double quote (\"), which cannot go into the double-quoted value "
                   "of an #SBATCH line\n"});
  cases.push_back({"--out " + Sh(out + "\"x"), "--out has a double quote (\")"});
  cases.push_back({"--out " + Sh(out + "\\x"), "--out has a backslash"});
  for (const Case& c : cases) {
    const Result r = box.Cli(kDry + std::string("--methods sac --seeds 0 ") + c.flags);
    EXPECT_EQ(r.code, 1) << c.flags << "\n" << r.out;
    EXPECT_TRUE(Has(r.out, "afbench: error: " + c.error)) << c.flags << "\n" << r.out;
    EXPECT_TRUE(OneLine(r.out)) << c.flags << ": expected one line:\n" << r.out;
    EXPECT_FALSE(fs::exists(box.Out())) << c.flags << ": something was written";
  }
  // the local backend writes no sbatch script: a double quote in its folder is fine
  const Result local = box.Cli(
      "sweep --backend local --dry-run --tasks maze2d-umaze --methods sac --seeds 0 --preset smoke "
      "--out " +
      Sh(box.Out() + "/a \"quoted\" sweep"));
  EXPECT_EQ(local.code, 0) << local.out;
}

TEST(SweepSlurmScriptTest, HandEditedSweepJsonSlurmFieldsAreRefusedByResubmit) {
  const Sandbox box("sweep_slurm_json");
  const std::string dir = box.Out() + "/sweep";
  Result r = box.Cli(kDry + std::string("--methods sac --seeds 0-1 --partition p1 --out ") + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json good = ReadJson(dir + "/sweep.json");
  const std::string cells = afb::ReadFile(dir + "/slurm/cells.sbatch");
  const std::string in = " in " + dir + "/sweep.json";
  struct Case {
    std::vector<std::string> field;
    std::string value, error;
  };
  const std::vector<Case> cases = {
      {{"slurm", "partition"}, "p1\n#SBATCH --uid=0", "slurm.partition" + in + " has a newline"},
      {{"slurm", "time"}, "1:00:00\r", "slurm.time" + in + " has a newline"},
      {{"slurm", "mem"}, "4G\n", "slurm.mem" + in + " has a newline"},
      {{"name"}, "a\nb", "name" + in + " has a newline or control character"},
      {{"name"}, "a\"b", "name" + in + " has a double quote"}};
  for (const Case& c : cases) {
    nlohmann::json edited = good;
    nlohmann::json* at = &edited;
    for (const std::string& key : c.field) at = &(*at)[key];
    *at = c.value;
    WriteJson(dir + "/sweep.json", edited);
    r = box.Cli("sweep resubmit " + dir + " --dry-run");
    EXPECT_EQ(r.code, 1) << c.error << "\n" << r.out;
    EXPECT_TRUE(Has(r.out, "afbench: error: " + c.error)) << r.out;
    EXPECT_TRUE(OneLine(r.out)) << c.error << ": expected one line:\n" << r.out;
    EXPECT_EQ(afb::ReadFile(dir + "/slurm/cells.sbatch"), cells) << "a script was rewritten";
    // the same sweep command again keeps the folder's name: refused the same way
    if (c.field[0] == "name") {
      r = box.Cli(kDry + std::string("--methods sac --seeds 0-1 --partition p1 --out ") + dir);
      EXPECT_EQ(r.code, 1) << r.out;
      EXPECT_TRUE(Has(r.out, "afbench: error: " + c.error)) << r.out;
      EXPECT_TRUE(OneLine(r.out)) << r.out;
    }
  }
  WriteJson(dir + "/sweep.json", good);
  r = box.Cli("sweep resubmit " + dir + " --dry-run");
  EXPECT_EQ(r.code, 0) << r.out;
}

TEST(SweepSlurmScriptTest, CellFolderOutsideTheSweepFolderIsRefused) {
  const Sandbox box("sweep_slurm_dir");
  const std::string dir = box.Out() + "/sweep";
  Result r = box.Cli(kDry + std::string("--methods sac --seeds 0-1 --out ") + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json good = ReadJson(dir + "/sweep.json");
  ASSERT_EQ(good["cells"].size(), 2u);
  const std::string absolute = (box.root / "abs").string();
  for (const std::string& bad :
       {std::string("../x"), std::string("maze2d-umaze/../../x"),
        std::string("maze2d-umaze/sac/../seed-1"), absolute, std::string("."), std::string(),
        std::string("maze2d-umaze/sac/seed-1/..")}) {
    nlohmann::json edited = good;
    edited["cells"][1]["dir"] = bad;
    WriteJson(dir + "/sweep.json", edited);
    const std::string error = "afbench: error: " + dir + "/sweep.json: cell 1 has dir " +
                              nlohmann::json(bad).dump() +
                              ", which is not a folder inside the sweep folder";
    for (const std::string& args : {"sweep resubmit " + dir + " --dry-run",
                                    "sweep cell " + dir + " --index 1", "sweep status " + dir}) {
      r = box.Cli(args);
      EXPECT_EQ(r.code, 1) << bad << ": " << args << "\n" << r.out;
      EXPECT_TRUE(Has(r.out, error)) << bad << ": " << args << "\n" << r.out;
      EXPECT_TRUE(OneLine(r.out)) << bad << ": " << args << ": expected one line:\n" << r.out;
    }
  }
  EXPECT_FALSE(fs::exists(box.Out() + "/x"));
  EXPECT_FALSE(fs::exists(absolute));
  EXPECT_FALSE(fs::exists(dir + "/maze2d-umaze")) << "no cell ran";
  // a path that stays inside once normalised is a cell folder like any other
  nlohmann::json dotted = good;
  dotted["cells"][1]["dir"] = "./maze2d-umaze/sac/seed-1";
  WriteJson(dir + "/sweep.json", dotted);
  r = box.Cli("sweep resubmit " + dir + " --dry-run");
  EXPECT_EQ(r.code, 0) << r.out;
}

}  // namespace
