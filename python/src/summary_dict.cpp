// A protobuf message as a Python dict, by walking its descriptor: what
// study::summary_json prints (every field, original names; a field with presence only when
// set, a message field only when set), with native Python values.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "module.hpp"

namespace dmpc::python {

namespace {

namespace pb = google::protobuf;

py::object value(const pb::Message& m, const pb::FieldDescriptor* f, int i) {
  const pb::Reflection* r = m.GetReflection();
  const bool rep = i >= 0;
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32: return py::int_(rep ? r->GetRepeatedInt32(m, f, i) : r->GetInt32(m, f));
    case pb::FieldDescriptor::CPPTYPE_INT64: return py::int_(rep ? r->GetRepeatedInt64(m, f, i) : r->GetInt64(m, f));
    case pb::FieldDescriptor::CPPTYPE_UINT32: return py::int_(rep ? r->GetRepeatedUInt32(m, f, i) : r->GetUInt32(m, f));
    case pb::FieldDescriptor::CPPTYPE_UINT64: return py::int_(rep ? r->GetRepeatedUInt64(m, f, i) : r->GetUInt64(m, f));
    case pb::FieldDescriptor::CPPTYPE_DOUBLE: return py::float_(rep ? r->GetRepeatedDouble(m, f, i) : r->GetDouble(m, f));
    case pb::FieldDescriptor::CPPTYPE_FLOAT: return py::float_(rep ? r->GetRepeatedFloat(m, f, i) : r->GetFloat(m, f));
    case pb::FieldDescriptor::CPPTYPE_BOOL: return py::bool_(rep ? r->GetRepeatedBool(m, f, i) : r->GetBool(m, f));
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      return py::str((rep ? r->GetRepeatedEnum(m, f, i) : r->GetEnum(m, f))->name());
    case pb::FieldDescriptor::CPPTYPE_STRING: {
      const std::string s = rep ? r->GetRepeatedString(m, f, i) : r->GetString(m, f);
      if (f->type() == pb::FieldDescriptor::TYPE_BYTES) return py::bytes(s);
      return py::reinterpret_steal<py::object>(PyUnicode_DecodeUTF8(s.data(), static_cast<Py_ssize_t>(s.size()), "replace"));
    }
    case pb::FieldDescriptor::CPPTYPE_MESSAGE: return message_to_dict(rep ? r->GetRepeatedMessage(m, f, i) : r->GetMessage(m, f));
  }
  return py::none();
}

}  // namespace

py::dict message_to_dict(const pb::Message& m) {
  py::dict d;
  const pb::Descriptor* desc = m.GetDescriptor();
  const pb::Reflection* r = m.GetReflection();
  for (int k = 0; k < desc->field_count(); ++k) {
    const pb::FieldDescriptor* f = desc->field(k);
    if (f->is_repeated()) {
      py::list l;
      for (int i = 0; i < r->FieldSize(m, f); ++i) l.append(value(m, f, i));
      d[py::str(f->name())] = std::move(l);
    } else if (!f->has_presence() || r->HasField(m, f)) {
      d[py::str(f->name())] = value(m, f, -1);
    }
  }
  return d;
}

}  // namespace dmpc::python
