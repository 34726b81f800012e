#!/usr/bin/python3
"""Schema check of Kubernetes manifests against the API's own types, offline.

The types are those of Debian's python3-kubernetes (the official Python client,
generated from the Kubernetes OpenAPI specification, 1.22 in Debian 12): each
object's apiVersion and kind name a model (apps/v1 StatefulSet ->
V1StatefulSet), and every field of the manifest must be one of that model's,
with a value of its type, recursively; a field the model requires must be
there. This is what `kubectl apply --validate` would check against a cluster's
schema. Fields newer than 1.22 are reported as unknown, except those listed in
NEWER_FIELDS (the gRPC probe), checked against their documented types.

usage: k8s_schema_check.py FILE...   (multi-document YAML; a kustomization
file is skipped). Prints one line per problem; exit 0 when there is none,
1 when there is one, 2 when the files cannot be read."""

import sys

import kubernetes.client as k8s
import yaml


# Fields newer than the client's 1.22 types that the manifests use, with their
# types from the Kubernetes API reference: the gRPC probe (1.24 beta, 1.27 GA).
NEWER_FIELDS = {
    ("V1Probe", "grpc"): "V1GRPCAction",
}
NEWER_TYPES = {
    "V1GRPCAction": ({"port": "int", "service": "str"}, {"port"}),  # fields, required
}


class Problems(list):
    def add(self, where, message):
        self.append(f"{where}: {message}")


def model_name(api_version, kind):
    version = api_version.split("/")[-1]
    return version[:1].upper() + version[1:] + kind


def check(value, type_name, where, problems):
    if value is None:
        return
    if type_name == "object":  # IntOrString, Quantity, free-form
        return
    if type_name in ("str", "datetime", "date"):
        if not isinstance(value, str):
            problems.add(where, f"must be a string, got {type(value).__name__} {value!r}")
        return
    if type_name == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            problems.add(where, f"must be an integer, got {value!r}")
        return
    if type_name == "float":
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            problems.add(where, f"must be a number, got {value!r}")
        return
    if type_name == "bool":
        if not isinstance(value, bool):
            problems.add(where, f"must be true or false, got {value!r}")
        return
    if type_name.startswith("list[") and type_name.endswith("]"):
        if not isinstance(value, list):
            problems.add(where, f"must be a list, got {type(value).__name__}")
            return
        for i, item in enumerate(value):
            check(item, type_name[5:-1], f"{where}[{i}]", problems)
        return
    if type_name.startswith("dict(") and type_name.endswith(")"):
        if not isinstance(value, dict):
            problems.add(where, f"must be a map, got {type(value).__name__}")
            return
        inner = type_name[5:-1].split(", ", 1)[1]
        for key, item in value.items():
            check(item, inner, f"{where}.{key}", problems)
        return
    if type_name in NEWER_TYPES:
        fields, required = NEWER_TYPES[type_name]
        if not isinstance(value, dict):
            problems.add(where, f"must be an object ({type_name}), got {type(value).__name__}")
            return
        for key, item in value.items():
            if key not in fields:
                problems.add(f"{where}.{key}", f"unknown field of {type_name}")
            else:
                check(item, fields[key], f"{where}.{key}", problems)
        for key in sorted(required - value.keys()):
            problems.add(where, f"{type_name}: the required field {key} is missing")
        return
    model = getattr(k8s, type_name, None)
    if model is None:
        problems.add(where, f"no type {type_name} in the Kubernetes client")
        return
    if not isinstance(value, dict):
        problems.add(where, f"must be an object ({type_name}), got {type(value).__name__}")
        return
    by_json = {json: attr for attr, json in model.attribute_map.items()}
    for key, item in value.items():
        attr = by_json.get(key)
        if attr is None and (type_name, key) in NEWER_FIELDS:
            check(item, NEWER_FIELDS[(type_name, key)], f"{where}.{key}", problems)
            continue
        if attr is None:
            problems.add(f"{where}.{key}", f"unknown field of {type_name}")
            continue
        check(item, model.openapi_types[attr], f"{where}.{key}", problems)
    # The generated constructor refuses a required field left out.
    kwargs = {by_json[key]: (item if not isinstance(item, (dict, list)) else object())
              for key, item in value.items() if key in by_json}
    try:
        model(**kwargs)
    except ValueError as error:
        problems.add(where, f"{type_name}: {error}")
    except TypeError:
        pass  # a placeholder the constructor inspected: the fields were checked above


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) >= 2 else 2
    problems = Problems()
    objects = 0
    for path in argv[1:]:
        try:
            with open(path, encoding="utf-8") as f:
                documents = list(yaml.safe_load_all(f))
        except (OSError, yaml.YAMLError) as error:
            print(f"{path}: cannot read: {error}", file=sys.stderr)
            return 2
        for n, doc in enumerate(documents):
            if doc is None:
                continue
            where = f"{path}#{n}"
            if not isinstance(doc, dict) or "kind" not in doc or "apiVersion" not in doc:
                problems.add(where, "not a Kubernetes object (no apiVersion and kind)")
                continue
            if doc["kind"] == "Kustomization":
                continue
            name = model_name(doc["apiVersion"], doc["kind"])
            where = f"{where} {doc['kind']} {doc.get('metadata', {}).get('name', '?')}"
            if getattr(k8s, name, None) is None:
                problems.add(where, f"unknown apiVersion/kind {doc['apiVersion']} {doc['kind']}")
                continue
            objects += 1
            check(doc, name, where, problems)
    for p in problems:
        print(p)
    print(f"k8s_schema_check: {objects} objects, {len(problems)} problems "
          f"(types of the Kubernetes client {k8s.__name__.split('.')[0]} "
          f"{__import__('kubernetes').__version__})")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
