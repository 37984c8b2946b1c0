// affpddl_run: run a tree `affpddl plan` wrote, as a robot's executor would (docs/nodes.md is the contract).
//
//   affpddl_run TREE.xml [--world WORLD.txt] [--action-ticks N] [--max-ticks N] [--groot PORT] [--remote]
//
// Every leaf of the tree's <TreeNodesModel> is registered with its ports as declared there (type
// affpddl::Pose / affpddl::PoseList / std::string), so BehaviorTree.CPP loads the XML exactly as written,
// ports included.  Actions are StatefulActionNodes that call a RobotInterface; conditions ask it.  The
// interface here is StubRobot: it logs each action's ports (the numbers parsed from their string form)
// and finishes the action after --action-ticks ticks (default 3).  Its conditions answer from a world
// file when one is given (lines `K ID port=value ... -> 0|1`: the truth of that condition once K actions
// have finished; the last K known at or before the present one is used), else true.  A real robot
// implements RobotInterface with its motion stack instead.
//
// --remote: the leaves are a RemoteRobot instead, which asks the process at the other end of stdin/stdout
// (affpddl.bt.remote: `affpddl simulate` runs its PyBullet leaves this way).  One request per line, each
// answered by one line on stdin:
//   `check UID ID port=value ...`   -> `1` | `0`
//   `start UID ID port=value ...`   -> `RUNNING` | `SUCCESS` | `FAILURE`
//   `running UID ID`                -> `RUNNING` | `SUCCESS` | `FAILURE`
//   `halt UID ID`                   -> `ok`
//   `tick T STATUS` (after each tick, the root's status) -> `go` | `stop`
// UID is the node instance's number in the tree (BT.CPP's UID()); every port of the leaf is sent as BT.CPP
// read it: a string port as written, a pose (list) as the numbers BT.CPP parsed (%.17g, `;` between numbers,
// `|` between poses); `%`, space, newline and carriage return in a value are sent as %25, %20, %0A, %0D.
// The last line is `status: STATUS`.
//
// Output, one line per event: `tick T: start ID`, `tick T: ID port = x y z qx qy qz qw` (%.17g),
// `tick T: done ID`, `tick T: halted ID`, `tick T: ID -> SUCCESS|FAILURE`; at the end `status: SUCCESS`.
// Exit 0 when the root succeeds, 1 when it fails or the ticks run out, 2 on a bad file.

#include <behaviortree_cpp/action_node.h>
#include <behaviortree_cpp/bt_factory.h>
#include <behaviortree_cpp/condition_node.h>
#ifdef AFFPDDL_GROOT
#include <behaviortree_cpp/loggers/groot2_publisher.h>
#endif

#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace affpddl
{
struct Pose
{
  double x = 0, y = 0, z = 0, qx = 0, qy = 0, qz = 0, qw = 1;
};
using PoseList = std::vector<Pose>;
}  // namespace affpddl

namespace BT
{
template <>
inline affpddl::Pose convertFromString(StringView str)
{
  auto parts = splitString(str, ';');
  if(parts.size() != 7)
  {
    throw RuntimeError("a pose is x;y;z;qx;qy;qz;qw, not: ", std::string(str));
  }
  double v[7];
  for(int i = 0; i < 7; i++)
  {
    v[i] = convertFromString<double>(parts[i]);
  }
  return { v[0], v[1], v[2], v[3], v[4], v[5], v[6] };
}

template <>
inline affpddl::PoseList convertFromString(StringView str)
{
  affpddl::PoseList out;
  for(const auto& part : splitString(str, '|'))
  {
    out.push_back(convertFromString<affpddl::Pose>(part));
  }
  return out;
}
}  // namespace BT

namespace affpddl
{
struct PortSpec
{
  std::string name, type;
};

struct NodeModel
{
  std::string kind, id;
  std::vector<PortSpec> ports;
};

// What the executor needs from a robot: start, poll and cancel a motion; answer a condition.
class RobotInterface
{
public:
  virtual ~RobotInterface() = default;
  // `uid`: the node instance (two leaves with the same ID and ports are two instances)
  virtual BT::NodeStatus start(int uid, const std::string& id, const std::map<std::string, std::string>& names,
                               const std::map<std::string, PoseList>& poses) = 0;  // RUNNING, SUCCESS or FAILURE
  virtual BT::NodeStatus poll(int uid, const std::string& id) = 0;  // RUNNING, SUCCESS or FAILURE
  virtual void cancel(int uid, const std::string& id) = 0;
  virtual bool check(int uid, const std::string& id, const std::map<std::string, std::string>& names,
                     const std::map<std::string, PoseList>& poses) = 0;
  virtual bool ticked(BT::NodeStatus) { return true; }  // after each tick: false stops the run
};

int tick_number = 0;

void print_pose(const Pose& p)
{
  std::printf(" %.17g %.17g %.17g %.17g %.17g %.17g %.17g", p.x, p.y, p.z, p.qx, p.qy, p.qz, p.qw);
}

class StubRobot : public RobotInterface
{
public:
  StubRobot(int action_ticks, std::string world_file) : action_ticks_(action_ticks)
  {
    if(world_file.empty())
    {
      return;
    }
    std::ifstream in(world_file);
    if(!in)
    {
      throw BT::RuntimeError("cannot read the world file ", world_file);
    }
    std::string line;
    while(std::getline(in, line))
    {
      std::istringstream words(line);
      int k;
      std::string key, word, arrow;
      if(!(words >> k >> key))
      {
        continue;
      }
      while(words >> word && word != "->")
      {
        key += " " + word;
      }
      int value = 1;
      words >> value;
      world_[key][k] = value != 0;
    }
    has_world_ = true;
  }

  BT::NodeStatus start(int, const std::string& id, const std::map<std::string, std::string>& names,
                       const std::map<std::string, PoseList>& poses) override
  {
    std::printf("tick %d: start %s", tick_number, id.c_str());
    for(const auto& [k, v] : names)
    {
      std::printf(" %s=%s", k.c_str(), v.c_str());
    }
    std::printf("\n");
    for(const auto& [k, list] : poses)
    {
      for(const auto& p : list)
      {
        std::printf("tick %d: %s %s =", tick_number, id.c_str(), k.c_str());
        print_pose(p);
        std::printf("\n");
      }
    }
    remaining_ = action_ticks_;
    return BT::NodeStatus::RUNNING;
  }

  BT::NodeStatus poll(int, const std::string& id) override
  {
    if(--remaining_ > 0)
    {
      return BT::NodeStatus::RUNNING;
    }
    done_++;
    std::printf("tick %d: done %s\n", tick_number, id.c_str());
    return BT::NodeStatus::SUCCESS;
  }

  void cancel(int, const std::string& id) override
  {
    std::printf("tick %d: halted %s\n", tick_number, id.c_str());
  }

  bool check(int, const std::string& id, const std::map<std::string, std::string>& names,
             const std::map<std::string, PoseList>&) override
  {
    bool value = true;
    if(has_world_)
    {
      std::string key = id;
      for(const auto& [k, v] : names)
      {
        key += " " + k + "=" + v;
      }
      auto found = world_.find(key);
      if(found != world_.end())
      {
        auto at = found->second.upper_bound(done_);
        if(at != found->second.begin())
        {
          value = std::prev(at)->second;
        }
      }
    }
    std::printf("tick %d: %s -> %s\n", tick_number, id.c_str(), value ? "SUCCESS" : "FAILURE");
    return value;
  }

private:
  int action_ticks_;
  int remaining_ = 0;
  int done_ = 0;  // actions finished so far
  bool has_world_ = false;
  std::map<std::string, std::map<int, bool>> world_;  // "ID port=value ..." -> actions done -> truth
};

// A value as one word of the remote protocol: %, space, newline and carriage return escaped.
std::string escaped(const std::string& value)
{
  std::string out;
  for(char c : value)
  {
    if(c == '%')
      out += "%25";
    else if(c == ' ')
      out += "%20";
    else if(c == '\n')
      out += "%0A";
    else if(c == '\r')
      out += "%0D";
    else
      out += c;
  }
  return out;
}

std::string pose_words(const PoseList& list)
{
  std::string out;
  char buffer[32];
  for(size_t i = 0; i < list.size(); i++)
  {
    const Pose& p = list[i];
    const double v[7] = { p.x, p.y, p.z, p.qx, p.qy, p.qz, p.qw };
    if(i > 0)
      out += "|";
    for(int k = 0; k < 7; k++)
    {
      std::snprintf(buffer, sizeof(buffer), "%.17g", v[k]);
      out += (k > 0 ? ";" : "") + std::string(buffer);
    }
  }
  return out;
}

// The leaves answered by the process at the other end of stdin/stdout (the protocol is in the header).
class RemoteRobot : public RobotInterface
{
public:
  BT::NodeStatus start(int uid, const std::string& id, const std::map<std::string, std::string>& names,
                       const std::map<std::string, PoseList>& poses) override
  {
    return status(ask("start", uid, id, ports(names, poses)));
  }
  BT::NodeStatus poll(int uid, const std::string& id) override
  {
    return status(ask("running", uid, id, ""));
  }
  void cancel(int uid, const std::string& id) override
  {
    ask("halt", uid, id, "");
  }
  bool check(int uid, const std::string& id, const std::map<std::string, std::string>& names,
             const std::map<std::string, PoseList>& poses) override
  {
    const std::string answer = ask("check", uid, id, ports(names, poses));
    if(answer != "0" && answer != "1")
      throw BT::RuntimeError("remote: a check is answered 0 or 1, not: ", answer);
    return answer == "1";
  }
  bool ticked(BT::NodeStatus root) override
  {
    std::printf("tick %d %s\n", tick_number, BT::toStr(root).c_str());
    std::fflush(stdout);
    return reply() == "go";
  }

private:
  static std::string ports(const std::map<std::string, std::string>& names,
                           const std::map<std::string, PoseList>& poses)
  {
    std::string out;
    for(const auto& [k, v] : names)
      out += " " + k + "=" + escaped(v);
    for(const auto& [k, list] : poses)
      out += " " + k + "=" + pose_words(list);
    return out;
  }
  static std::string reply()
  {
    std::string line;
    if(!std::getline(std::cin, line))
      throw BT::RuntimeError("remote: the controller closed the pipe");
    return line;
  }
  static std::string ask(const char* what, int uid, const std::string& id, const std::string& rest)
  {
    std::printf("%s %d %s%s\n", what, uid, id.c_str(), rest.c_str());
    std::fflush(stdout);
    return reply();
  }
  static BT::NodeStatus status(const std::string& answer)
  {
    if(answer == "RUNNING")
      return BT::NodeStatus::RUNNING;
    if(answer == "SUCCESS")
      return BT::NodeStatus::SUCCESS;
    if(answer == "FAILURE")
      return BT::NodeStatus::FAILURE;
    throw BT::RuntimeError("remote: an action is answered RUNNING, SUCCESS or FAILURE, not: ", answer);
  }
};

// The ports of a leaf: names as strings, poses parsed (a single pose is a list of one).  A port of the
// node type that this leaf does not set (an action the planner computed no numbers for) is left out.
void read_ports(BT::TreeNode& node, const NodeModel& model, std::map<std::string, std::string>& names,
                std::map<std::string, PoseList>& poses)
{
  for(const auto& port : model.ports)
  {
    if(static_cast<const BT::TreeNode&>(node).config().input_ports.count(port.name) == 0)
    {
      continue;
    }
    if(port.type == "affpddl::Pose")
    {
      auto value = node.getInput<Pose>(port.name);
      if(!value)
      {
        throw BT::RuntimeError(value.error());
      }
      poses[port.name] = { value.value() };
    }
    else if(port.type == "affpddl::PoseList")
    {
      auto value = node.getInput<PoseList>(port.name);
      if(!value)
      {
        throw BT::RuntimeError(value.error());
      }
      poses[port.name] = value.value();
    }
    else
    {
      auto value = node.getInput<std::string>(port.name);
      if(!value)
      {
        throw BT::RuntimeError(value.error());
      }
      names[port.name] = value.value();
    }
  }
}

class RobotAction : public BT::StatefulActionNode
{
public:
  RobotAction(const std::string& name, const BT::NodeConfig& config, const NodeModel& model,
              RobotInterface& robot)
    : BT::StatefulActionNode(name, config), model_(model), robot_(robot)
  {}

  BT::NodeStatus onStart() override
  {
    std::map<std::string, std::string> names;
    std::map<std::string, PoseList> poses;
    read_ports(*this, model_, names, poses);
    return robot_.start(UID(), model_.id, names, poses);
  }
  BT::NodeStatus onRunning() override
  {
    return robot_.poll(UID(), model_.id);
  }
  void onHalted() override
  {
    robot_.cancel(UID(), model_.id);
  }

private:
  const NodeModel& model_;
  RobotInterface& robot_;
};

class RobotCondition : public BT::ConditionNode
{
public:
  RobotCondition(const std::string& name, const BT::NodeConfig& config, const NodeModel& model,
                 RobotInterface& robot)
    : BT::ConditionNode(name, config), model_(model), robot_(robot)
  {}

  BT::NodeStatus tick() override
  {
    std::map<std::string, std::string> names;
    std::map<std::string, PoseList> poses;
    read_ports(*this, model_, names, poses);
    return robot_.check(UID(), model_.id, names, poses) ? BT::NodeStatus::SUCCESS : BT::NodeStatus::FAILURE;
  }

private:
  const NodeModel& model_;
  RobotInterface& robot_;
};

// The <TreeNodesModel> entries of the file: kind, ID, each input port's name and type.
std::vector<NodeModel> read_models(const std::string& text)
{
  std::vector<NodeModel> out;
  auto begin = text.find("<TreeNodesModel>");
  auto end = text.find("</TreeNodesModel>");
  if(begin == std::string::npos || end == std::string::npos)
  {
    return out;
  }
  std::string section = text.substr(begin, end - begin);
  std::regex node(R"re(<(Action|Condition) ID="([^"]+)"\s*(/?)>)re");
  std::regex port(R"re(<input_port name="([^"]+)"(?: type="([^"]*)")?)re");
  for(std::sregex_iterator it(section.begin(), section.end(), node), stop; it != stop; ++it)
  {
    NodeModel model{ (*it)[1], (*it)[2], {} };
    if((*it)[3] != "/")
    {
      auto from = it->position() + it->length();
      auto to = section.find("</" + model.kind + ">", from);
      std::string body = section.substr(from, to - from);
      for(std::sregex_iterator p(body.begin(), body.end(), port); p != stop; ++p)
      {
        model.ports.push_back({ (*p)[1], (*p)[2].matched ? std::string((*p)[2]) : "std::string" });
      }
    }
    out.push_back(model);
  }
  return out;
}
}  // namespace affpddl

int main(int argc, char** argv)
{
  using namespace affpddl;
  std::string tree_file, world_file;
  int action_ticks = 3, max_ticks = 2000, groot_port = 0;
  bool remote = false;
  for(int i = 1; i < argc; i++)
  {
    std::string arg = argv[i];
    auto next = [&]() -> std::string {
      if(i + 1 >= argc)
      {
        std::cerr << "affpddl_run: " << arg << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if(arg == "--world")
      world_file = next();
    else if(arg == "--action-ticks")
      action_ticks = std::stoi(next());
    else if(arg == "--max-ticks")
      max_ticks = std::stoi(next());
    else if(arg == "--groot")
      groot_port = std::stoi(next());
    else if(arg == "--remote")
      remote = true;
    else if(tree_file.empty())
      tree_file = arg;
    else
    {
      std::cerr << "usage: affpddl_run TREE.xml [--world FILE] [--action-ticks N] [--max-ticks N] [--groot PORT] [--remote]\n";
      return 2;
    }
  }
  if(tree_file.empty() || action_ticks < 1)
  {
    std::cerr << "usage: affpddl_run TREE.xml [--world FILE] [--action-ticks N] [--max-ticks N] [--groot PORT] [--remote]\n";
    return 2;
  }
  try
  {
    std::ifstream in(tree_file);
    if(!in)
    {
      std::cerr << tree_file << ": error: cannot read file\n";
      return 2;
    }
    std::stringstream buffer;
    buffer << in.rdbuf();
    const std::string text = buffer.str();

    std::unique_ptr<RobotInterface> robot_owner;
    if(remote)
      robot_owner = std::make_unique<RemoteRobot>();
    else
      robot_owner = std::make_unique<StubRobot>(action_ticks, world_file);
    RobotInterface& robot = *robot_owner;
    static std::vector<NodeModel> models;  // referenced by the nodes for the program's life
    models = read_models(text);
    BT::BehaviorTreeFactory factory;
    for(const auto& model : models)
    {
      BT::TreeNodeManifest manifest;
      manifest.registration_ID = model.id;
      for(const auto& port : model.ports)
      {
        if(port.type == "affpddl::Pose")
          manifest.ports.insert(BT::InputPort<Pose>(port.name));
        else if(port.type == "affpddl::PoseList")
          manifest.ports.insert(BT::InputPort<PoseList>(port.name));
        else
          manifest.ports.insert(BT::InputPort<std::string>(port.name));
      }
      const NodeModel* m = &model;
      if(model.kind == "Action")
      {
        manifest.type = BT::NodeType::ACTION;
        factory.registerBuilder(manifest, [m, &robot](const std::string& name, const BT::NodeConfig& config) {
          return std::make_unique<RobotAction>(name, config, *m, robot);
        });
      }
      else
      {
        manifest.type = BT::NodeType::CONDITION;
        factory.registerBuilder(manifest, [m, &robot](const std::string& name, const BT::NodeConfig& config) {
          return std::make_unique<RobotCondition>(name, config, *m, robot);
        });
      }
    }
    auto tree = factory.createTreeFromText(text);
#ifdef AFFPDDL_GROOT
    std::unique_ptr<BT::Groot2Publisher> publisher;
    if(groot_port > 0)
    {
      publisher = std::make_unique<BT::Groot2Publisher>(tree, groot_port);
    }
#else
    if(groot_port > 0)
    {
      std::cerr << "affpddl_run: built without Groot2 (configure with -DAFFPDDL_GROOT=ON, needs ZeroMQ)\n";
    }
#endif
    BT::NodeStatus status = BT::NodeStatus::RUNNING;
    for(tick_number = 0; tick_number < max_ticks && status == BT::NodeStatus::RUNNING; tick_number++)
    {
      status = tree.tickExactlyOnce();
      if(!robot.ticked(status))
      {
        break;
      }
    }
    tree.haltTree();
    std::printf("status: %s\n", BT::toStr(status).c_str());
    return status == BT::NodeStatus::SUCCESS ? 0 : 1;
  }
  catch(const std::exception& exc)
  {
    std::cerr << tree_file << ": error: " << exc.what() << "\n";
    return 2;
  }
}
