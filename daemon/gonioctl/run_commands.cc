// gonioctl's commands of runs: submit (and --wait), runs, show, export, fit (commands.h).
#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "commands.h"
#include "format.h"
#include "gonio/api/client_wait.h"
#include "gonio/common/toml_reader.h"
#include "gonio/plan/plan_file.h"

namespace gonio::gonioctl {

Result<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    return make_error(ErrorCode::kIo, "cannot read {}: {}", path, std::strerror(err));
  }
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

namespace {

using nlohmann::json;

// The request of a plan file: its text, its name and, for a list plan, its sample file under
// the name the plan gives it (the daemon may not see the client's folders).
Result<api::SubmitRequest> submit_request(const std::string& path, bool allow_uncalibrated) {
  auto plan = plan::load_plan(path);  // the daemon's own checks, before anything is sent
  if (!plan) return make_error(plan.error());
  auto text = read_text(path);
  if (!text) return make_error(text.error());
  api::SubmitRequest request;
  request.plan = *text;
  request.plan_name = std::filesystem::path(path).filename().string();
  request.allow_uncalibrated = allow_uncalibrated;
  if (plan->strategy == plan::Strategy::kList) {
    auto doc = TomlTable::parse_string(*text, path);
    if (!doc) return make_error(doc.error());
    auto targets = doc->table("targets");
    if (!targets) return make_error(targets.error());
    auto list = targets->table("list");
    if (!list) return make_error(list.error());
    auto name = list->string("file");
    if (!name) return make_error(name.error());
    auto file = read_text(plan->list.file);
    if (!file)
      return make_error(ErrorCode::kIo, "{} = \"{}\": {}", list->where("file"), *name,
                        file.error().message);
    request.files[*name] = std::move(*file);
  }
  return request;
}

void print_line_to(std::FILE* out, const std::string& line) {
  std::fprintf(out, "%s\n", line.c_str());
  std::fflush(out);
}

}  // namespace

Result<void> write_output(const std::string& path, const std::string& bytes) {
  const std::string temp = path + ".part";
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    return make_error(ErrorCode::kIo, "cannot write {}: {}", temp, std::strerror(err));
  }
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      ::unlink(temp.c_str());
      return make_error(ErrorCode::kIo, "cannot write {}: {}", temp, std::strerror(err));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0 || std::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    return make_error(ErrorCode::kIo, "cannot write {}: {}", path, std::strerror(err));
  }
  return {};
}

int cmd_submit(Context& ctx, const SubmitArgs& args) {
  auto request = submit_request(args.plan_path, args.allow_uncalibrated);
  if (!request) return report(ctx, kExitRefused, request.error().message);
  auto submitted = ctx.client.submit(*request);
  if (!submitted) return report(ctx, submitted.error());
  if (!args.wait) {
    if (ctx.json)
      print_json(*submitted);
    else
      print_text(submit_text(*submitted));
    return kExitOk;
  }
  const json& id = field(*submitted, "run");
  if (!id.is_number_integer()) {
    api::ApiError e;
    e.code = ErrorCode::kProtocol;
    e.message = fmt::format("the daemon's answer to the submission has no run id: {}",
                            submitted->dump().substr(0, 200));
    e.http_status = 201;
    return report(ctx, e);
  }
  const std::int64_t run = id.get<std::int64_t>();
  // Lines of what happens go to stdout, or to stderr when stdout is for the JSON document.
  std::FILE* lines = ctx.json ? stderr : stdout;
  if (!ctx.json) print_text(submit_text(*submitted));
  api::WaitOptions options;
  options.give_up_after = ctx.retry_for;
  auto waited = api::wait_for_run(ctx.client, run, options,
                                  [&](const std::string& line) { print_line_to(lines, line); });
  if (!waited) return report(ctx, waited.error());
  const int code = exit_code_for(waited->outcome);
  if (ctx.json)
    print_json({{"submitted", *submitted},
                {"outcome", std::string(api::to_string(waited->outcome))},
                {"reason", waited->reason},
                {"run", waited->run},
                {"exit_code", code}});
  return code;
}

int cmd_runs(Context& ctx) {
  auto runs = ctx.client.runs();
  if (!runs) return report(ctx, runs.error());
  if (ctx.json)
    print_json(*runs);
  else
    print_text(runs_text(*runs));
  return kExitOk;
}

int cmd_show(Context& ctx, std::int64_t run, bool targets) {
  auto shown = ctx.client.run(run, targets);
  if (!shown) return report(ctx, shown.error());
  if (ctx.json)
    print_json(*shown);
  else
    print_text(run_text(*shown));
  return kExitOk;
}

int cmd_export(Context& ctx, std::int64_t run, const api::ExportRequest& request,
               const std::string& output) {
  auto bytes = ctx.client.export_run(run, request);
  if (!bytes) return report(ctx, bytes.error());
  if (output.empty() || output == "-") {
    print_text(*bytes);
    return kExitOk;
  }
  if (auto written = write_output(output, *bytes); !written)
    return report(ctx, kExitRefused, written.error().message);
  if (ctx.json)
    print_json({{"run", run},
                {"format", std::string(api::to_string(request.format))},
                {"file", output},
                {"bytes", bytes->size()}});
  else
    print_text(fmt::format("wrote {} ({} bytes, run {} as {})\n", output, bytes->size(), run,
                           api::to_string(request.format)));
  return kExitOk;
}

int cmd_fit(Context& ctx, std::int64_t run, const std::string& model, const std::string& loss) {
  auto fitted = ctx.client.fit(run, model, loss);
  if (!fitted) return report(ctx, fitted.error());
  if (ctx.json)
    print_json(*fitted);
  else
    print_text(fit_text(*fitted));
  return kExitOk;
}

}  // namespace gonio::gonioctl
