// Building, folding, writing and loading the instruction network.
#include "instruction/instruction_net.h"

#include "dodont/file_io.h"
#include "nn/checkpoint.h"
#include "nn/conv2d.h"
#include "nn/init.h"
#include "nn/linear.h"

namespace dodont::instruction {

nn::Sequential make_instruction_net(const InstructionConfig& c, nn::Rng& rng) {
  nn::Sequential net;
  nn::Index h = c.height, w = c.width, cin = 6;
  for (const int cout : c.channels) {
    nn::Conv2dSpec spec;
    spec.height = h;
    spec.width = w;
    spec.in_channels = cin;
    spec.out_channels = cout;
    spec.kernel = c.kernel;
    spec.stride = c.stride;
    nn::Conv2d& conv = net.emplace<nn::Conv2d>(spec);
    nn::pytorch_default_init(conv, rng);
    net.emplace<nn::Relu>();
    h = conv.out_height();
    w = conv.out_width();
    cin = cout;
  }
  nn::Index in = h * w * cin;
  for (const int width : c.hidden) {
    nn::pytorch_default_init(net.emplace<nn::Linear>(in, width), rng);
    net.emplace<nn::Relu>();
    in = width;
  }
  nn::pytorch_default_init(net.emplace<nn::Linear>(in, 1), rng);
  net.emplace<nn::Tanh>();
  return net;
}

nn::Sequential to_deploy_form(const nn::Sequential& training_net) {
  nn::Sequential out;
  const size_t n = training_net.size();
  for (size_t i = 0; i + 1 < n; ++i) out.add(training_net.layer(i).clone());
  auto& last = static_cast<nn::Linear&>(out.layer(out.size() - 1));
  last.weight *= 2.0f;
  last.bias *= 2.0f;
  out.emplace<nn::Sigmoid>();
  return out;
}

bool add_instruction_graph(ModelWriter& w, const nn::Sequential& deploy_net, int height, int width,
                           const CameraRecord* camera, std::string* error) {
  if (!nn::write_sequential(w, "instruction", deploy_net, error)) return false;
  w.set_u32("instruction.frame_height", static_cast<uint32_t>(height));
  w.set_u32("instruction.frame_width", static_cast<uint32_t>(width));
  w.set_string("instruction.input_layout", "HxWx6: RGB of s then RGB of s', top row first");
  w.set_f32("instruction.input_scale", 1.0f / 255.0f);
  w.set_string("instruction.output", "p_hat in [0, 1] = (tanh(x) + 1) / 2, folded as sigmoid(2x)");
  if (camera != nullptr) w.set_string("instruction.camera", to_json(*camera));
  return true;
}

namespace {

// The checkpoint file loaded; error names the file.
bool load_model(const std::string& path, FileStorage* storage, Model* m, std::string* error) {
  size_t size = 0;
  if (!read_file_aligned(path, storage, &size, error)) return false;
  Error err;
  if (model_load(reinterpret_cast<const uint8_t*>(storage->data()), size, m, &err) != Status::kOk) {
    *error = path + ": " + err.message;
    return false;
  }
  return true;
}

}  // namespace

bool load_float_graph(const std::string& path, const std::string& graph, nn::Sequential* net,
                      std::string* error) {
  FileStorage storage;
  Model m{};
  if (!load_model(path, &storage, &m, error)) return false;
  if (!nn::read_sequential(m, graph, net, error)) {
    *error = path + ": " + *error;
    return false;
  }
  return true;
}

bool load_instruction_net(const std::string& path, nn::Sequential* deploy_net, int* height,
                          int* width, std::optional<CameraRecord>* camera, std::string* error) {
  FileStorage storage;
  Model m{};
  if (!load_model(path, &storage, &m, error)) return false;
  if (!nn::read_sequential(m, "instruction", deploy_net, error)) {
    *error = path + ": " + *error;
    return false;
  }
  if (deploy_net->size() == 0 || std::string(deploy_net->layer(0).kind()) != "conv2d") {
    *error = path + ": graph 'instruction' does not start with a conv2d";
    return false;
  }
  const nn::Conv2dSpec& s = static_cast<const nn::Conv2d&>(deploy_net->layer(0)).spec();
  if (s.in_channels != 6 || deploy_net->out_features() != 1) {
    *error = path + ": graph 'instruction' takes " + std::to_string(s.in_channels) +
             " channels and gives " + std::to_string(deploy_net->out_features()) +
             " outputs; an instruction network takes 6 (two RGB frames) and gives 1";
    return false;
  }
  *height = static_cast<int>(s.height);
  *width = static_cast<int>(s.width);
  if (camera != nullptr) {
    camera->reset();
    const char* text = nullptr;
    uint32_t bytes = 0;
    if (model_meta_string(m, "instruction.camera", &text, &bytes)) {
      try {
        *camera = camera_record_from_json(std::string(text, bytes), path);
      } catch (const std::exception& e) {
        *error = e.what();
        return false;
      }
    }
  }
  return true;
}

}  // namespace dodont::instruction
