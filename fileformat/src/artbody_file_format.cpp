// usd-artbody's SdfFileFormat shim: one read-only format (target "usd") per extension our
// Python readers hold. Read() asks the Python package for the layer's content (the stage the
// `import` / `new-body` / `bind` commands make) and hands it to USD:
//   "usdc\n<path>"  a cached crate file: read by the usdc format straight into the layer
//   "usda\n<text>"  small content: parsed by the usda format
//   "error\n<msg>"  posted as a runtime error; USD then reports "Failed to open layer".
// The Python C API is looked up with dlsym (no libpython link); the GIL is taken around the
// call, so reads on USD's worker threads are safe.
#include "pxr_compat.h"

#include <dlfcn.h>

#include <cstddef>
#include <map>
#include <mutex>
#include <ostream>
#include <string>

namespace {

// ---- the few Python C API functions we need, found in the running process ------------------
struct PyObj;
using PyIsInit = int (*)();
using PyGilEnsure = int (*)();
using PyGilRelease = void (*)(int);
using PyImport = PyObj *(*)(const char *);
using PyGetAttr = PyObj *(*)(PyObj *, const char *);
using PyCallFunction = PyObj *(*)(PyObj *, const char *, ...);
using PyAsUtf8 = const char *(*)(PyObj *, std::ptrdiff_t *);
using PyDecRef = void (*)(PyObj *);
using PyErrFetch = void (*)(PyObj **, PyObj **, PyObj **);
using PyStr = PyObj *(*)(PyObj *);

struct PythonApi {
    PyIsInit isInitialized = nullptr;
    PyGilEnsure gilEnsure = nullptr;
    PyGilRelease gilRelease = nullptr;
    PyImport importModule = nullptr;
    PyGetAttr getAttr = nullptr;
    PyCallFunction callFunction = nullptr;
    PyAsUtf8 asUtf8 = nullptr;
    PyDecRef decRef = nullptr;
    PyErrFetch errFetch = nullptr;
    PyStr str = nullptr;

    bool Load() {
        isInitialized = reinterpret_cast<PyIsInit>(dlsym(RTLD_DEFAULT, "Py_IsInitialized"));
        gilEnsure = reinterpret_cast<PyGilEnsure>(dlsym(RTLD_DEFAULT, "PyGILState_Ensure"));
        gilRelease = reinterpret_cast<PyGilRelease>(dlsym(RTLD_DEFAULT, "PyGILState_Release"));
        importModule = reinterpret_cast<PyImport>(dlsym(RTLD_DEFAULT, "PyImport_ImportModule"));
        getAttr = reinterpret_cast<PyGetAttr>(dlsym(RTLD_DEFAULT, "PyObject_GetAttrString"));
        callFunction =
            reinterpret_cast<PyCallFunction>(dlsym(RTLD_DEFAULT, "PyObject_CallFunction"));
        asUtf8 = reinterpret_cast<PyAsUtf8>(dlsym(RTLD_DEFAULT, "PyUnicode_AsUTF8AndSize"));
        decRef = reinterpret_cast<PyDecRef>(dlsym(RTLD_DEFAULT, "Py_DecRef"));
        errFetch = reinterpret_cast<PyErrFetch>(dlsym(RTLD_DEFAULT, "PyErr_Fetch"));
        str = reinterpret_cast<PyStr>(dlsym(RTLD_DEFAULT, "PyObject_Str"));
        return isInitialized && gilEnsure && gilRelease && importModule && getAttr &&
               callFunction && asUtf8 && decRef && errFetch && str;
    }
};

const PythonApi *GetPython() {
    static PythonApi api;
    static const bool ok = api.Load();
    return ok ? &api : nullptr;
}

// The message of the pending Python exception (and clears it).
std::string TakePythonError(const PythonApi &py) {
    PyObj *type = nullptr, *value = nullptr, *tb = nullptr;
    py.errFetch(&type, &value, &tb);
    std::string msg = "unknown Python error";
    if (value) {
        if (PyObj *s = py.str(value)) {
            std::ptrdiff_t n = 0;
            if (const char *c = py.asUtf8(s, &n)) msg.assign(c, static_cast<size_t>(n));
            py.decRef(s);
        }
    }
    for (PyObj *o : {type, value, tb})
        if (o) py.decRef(o);
    return msg;
}

const char kModule[] = "usd_artbody.fileformat.layer_content";
const char kFunction[] = "read_for_plugin";

// Ask Python for the layer content of `path` with the format arguments `args`.
std::string CallPython(const std::string &path, const std::string &args) {
    const PythonApi *py = GetPython();
    if (!py || !py->isInitialized())
        return "error\nusd-artbody's file format needs a Python interpreter with the "
               "usd_artbody package (none is running in this process)";
    const int gil = py->gilEnsure();
    std::string out;
    PyObj *module = py->importModule(kModule);
    if (!module) {
        out = std::string("error\ncannot import ") + kModule + ": " + TakePythonError(*py);
    } else {
        PyObj *fn = py->getAttr(module, kFunction);
        PyObj *res = fn ? py->callFunction(fn, "ss", path.c_str(), args.c_str()) : nullptr;
        std::ptrdiff_t n = 0;
        const char *c = res ? py->asUtf8(res, &n) : nullptr;
        if (c)
            out.assign(c, static_cast<size_t>(n));
        else
            out = std::string("error\n") + kModule + "." + kFunction + ": " +
                  TakePythonError(*py);
        if (res) py->decRef(res);
        if (fn) py->decRef(fn);
        py->decRef(module);
    }
    py->gilRelease(gil);
    return out;
}

// The format arguments of each layer, recorded when SdfLayer instantiates it (a layer's
// arguments are not reachable through SdfFileFormat's API; including sdf/layer.h would pull
// TBB headers that do not match usd-core's bundled TBB).
std::mutex gArgsMutex;
std::map<const SdfLayer *, std::string> gArgs;

}  // namespace

class ArtbodyFileFormat : public SdfFileFormat {
public:
    ArtbodyFileFormat(const char *formatId, const char *extension)
        : SdfFileFormat(TfToken(formatId), TfToken("1.0"), TfToken("usd"), extension) {}

    bool CanRead(const std::string &) const override { return true; }

    bool Read(SdfLayer *layer, const std::string &resolvedPath,
              bool metadataOnly) const override {
        std::string args;
        {
            std::lock_guard<std::mutex> lock(gArgsMutex);
            auto it = gArgs.find(layer);
            if (it != gArgs.end()) args = it->second;
        }
        const std::string reply = CallPython(resolvedPath, args);
        const size_t nl = reply.find('\n');
        const std::string kind = reply.substr(0, nl);
        const std::string body = nl == std::string::npos ? std::string() : reply.substr(nl + 1);
        if (kind == "usdc") {
            SdfFileFormatConstPtr usdc = SdfFileFormat::FindById(TfToken("usdc"));
            return usdc && usdc->Read(layer, body, metadataOnly);
        }
        if (kind == "usda") return _Usda() && _Usda()->ReadFromString(layer, body);
        TF_RUNTIME_ERROR("%s", body.empty() ? reply.c_str() : body.c_str());
        return false;
    }

    // A layer's ImportFromString/ExportToString dispatch to its own format: forward to usda.
    bool ReadFromString(SdfLayer *layer, const std::string &str) const override {
        return _Usda() && _Usda()->ReadFromString(layer, str);
    }
    bool WriteToString(const SdfLayer &layer, std::string *str,
                       const std::string &comment) const override {
        return _Usda() && _Usda()->WriteToString(layer, str, comment);
    }
    bool WriteToStream(const SdfSpecHandle &spec, std::ostream &out,
                       size_t indent) const override {
        return _Usda() && _Usda()->WriteToStream(spec, out, indent);
    }

protected:
    SdfLayer *_InstantiateNewLayer(const SdfFileFormatConstPtr &fileFormat,
                                   const std::string &identifier, const std::string &realPath,
                                   const ArAssetInfo &assetInfo,
                                   const FileFormatArguments &args) const override {
        SdfLayer *layer = SdfFileFormat::_InstantiateNewLayer(fileFormat, identifier, realPath,
                                                              assetInfo, args);
        std::string joined;
        for (const auto &kv : args) {
            if (!joined.empty()) joined += '&';
            joined += kv.first + '=' + kv.second;
        }
        std::lock_guard<std::mutex> lock(gArgsMutex);
        gArgs[layer] = joined;
        return layer;
    }

private:
    static SdfFileFormatConstPtr _Usda() { return SdfFileFormat::FindById(TfToken("usda")); }
};

// One class per extension (their names and format ids are in plugInfo.json): the list comes
// from CMake's ARTBODY_EXTENSIONS through formats.inc.
#define ARTBODY_FORMAT(EXT)                                                                 \
    class ArtbodyFileFormat_##EXT : public ArtbodyFileFormat {                             \
    public:                                                                                \
        ArtbodyFileFormat_##EXT() : ArtbodyFileFormat("artbody_" #EXT, #EXT) {}             \
    };
#include "formats.inc"
#undef ARTBODY_FORMAT

TF_REGISTRY_FUNCTION(TfType) {
#define ARTBODY_FORMAT(EXT) SDF_DEFINE_FILE_FORMAT(ArtbodyFileFormat_##EXT, SdfFileFormat);
#include "formats.inc"
#undef ARTBODY_FORMAT
}
