#!/usr/bin/env python3
"""Offline structural check of the Kubernetes manifests in deploy/k8s/.

Debian 12 packages no Kubernetes schema validator (no kubeconform, no kubeval)
and no cluster can run here, so this checks, per kind, the fields the API
server requires and the references between objects that kubectl would only
catch on a live cluster:
  * every object: apiVersion matching its kind, metadata.name a DNS-1123 name,
    the app.kubernetes.io/name label;
  * the kustomization: its resources exist, its configMapGenerator entries;
  * Deployments and StatefulSets: replicas, a selector that matches the pod
    template's labels, a StatefulSet's serviceName naming a Service, its
    volumeClaimTemplates; containers with name, image, command, resources
    (requests and limits), named container ports, readiness and liveness
    probes whose ports are declared (gRPC probes need Kubernetes 1.24+),
    volume mounts that name a volume or claim template, env values from a
    generated ConfigMap key, and every $(VAR) of the args defined in env;
  * the Prometheus annotations (prometheus.io/scrape, port, path) on every
    pod template, the port being a declared container port;
  * Services: a selector that matches exactly one workload, target ports that
    the workload declares;
  * every --flag=host:port in the args naming a Service and one of its ports.
Reads a kustomization directory (default deploy/k8s), or with --rendered the
output of `kubectl kustomize` (generated names then carry their hash suffix).
Prints one line per problem; exit 0 when there is none."""

import argparse
import os
import re
import sys

import yaml

API_VERSIONS = {
    "Namespace": "v1",
    "Service": "v1",
    "ConfigMap": "v1",
    "Deployment": "apps/v1",
    "StatefulSet": "apps/v1",
}
WORKLOADS = {"Deployment", "StatefulSet"}
DNS1123 = re.compile(r"^[a-z0-9]([-a-z0-9]*[a-z0-9])?$")
KUSTOMIZATION_KEYS = {"apiVersion", "kind", "namespace", "commonLabels", "resources",
                      "generatorOptions", "configMapGenerator", "images"}


class Checker:
    def __init__(self):
        self.problems = []
        self.checks = 0

    def expect(self, condition, where, message):
        self.checks += 1
        if not condition:
            self.problems.append(f"{where}: {message}")
        return condition


def load_documents(path):
    with open(path, encoding="utf-8") as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


def load_kustomization(directory, c):
    """The objects of a kustomization: its resources, and one ConfigMap per
    configMapGenerator entry (data from its literals, labels from
    generatorOptions)."""
    path = os.path.join(directory, "kustomization.yaml")
    docs = load_documents(path)
    c.expect(len(docs) == 1, path, "must hold one document")
    k = docs[0]
    c.expect(k.get("kind") == "Kustomization", path, "kind must be Kustomization")
    unknown = set(k) - KUSTOMIZATION_KEYS
    c.expect(not unknown, path, f"keys not understood by this check: {sorted(unknown)}")
    objects = []
    for resource in k.get("resources", []):
        file = os.path.join(directory, resource)
        if c.expect(os.path.isfile(file), path, f"resource '{resource}' does not exist"):
            objects += [(f"{resource}: {d.get('kind')}/{(d.get('metadata') or {}).get('name')}", d)
                        for d in load_documents(file)]
    for i, gen in enumerate(k.get("configMapGenerator", [])):
        where = f"{path}: configMapGenerator[{i}]"
        data = {}
        for literal in gen.get("literals", []):
            if c.expect("=" in literal, where, f"literal '{literal}' is not KEY=VALUE"):
                key, value = literal.split("=", 1)
                data[key] = value
        c.expect(bool(gen.get("name")), where, "needs a name")
        c.expect(bool(data), where, "needs literals")
        objects.append((f"{where} {gen.get('name')}", {
            "apiVersion": "v1", "kind": "ConfigMap",
            "metadata": {"name": gen.get("name"), "labels": (k.get("generatorOptions") or {}).get("labels", {})},
            "data": data}))
    return objects


def load_rendered(path):
    return [(f"{path}: {d.get('kind')}/{(d.get('metadata') or {}).get('name')}", d) for d in load_documents(path)]


def port_numbers(container):
    """{name or number: number} of a container's declared ports."""
    ports = {}
    for p in container.get("ports", []):
        ports[p.get("containerPort")] = p.get("containerPort")
        if p.get("name"):
            ports[p["name"]] = p.get("containerPort")
    return ports


def check_probe(c, where, probe, ports, kind):
    if not c.expect(isinstance(probe, dict), where, f"needs a {kind}"):
        return
    handlers = [h for h in ("grpc", "httpGet", "tcpSocket", "exec") if h in probe]
    if not c.expect(len(handlers) == 1, where, f"{kind} needs exactly one handler, has {handlers}"):
        return
    handler = probe[handlers[0]]
    if handlers[0] == "grpc":
        c.expect(isinstance(handler.get("port"), int), where, f"{kind}.grpc.port must be a number")
    if handlers[0] in ("grpc", "httpGet", "tcpSocket"):
        c.expect(handler.get("port") in ports, where,
                 f"{kind} port {handler.get('port')!r} is not a declared container port")
    if handlers[0] == "exec":
        command = handler.get("command")
        c.expect(isinstance(command, list) and command and all(isinstance(a, str) for a in command),
                 where, f"{kind}.exec.command must be a list of strings")


def check_container(c, where, container, volumes, configmaps):
    for field in ("name", "image", "command"):
        c.expect(bool(container.get(field)), where, f"container needs '{field}'")
    c.expect(DNS1123.match(str(container.get("name", ""))) is not None, where, "container name is not DNS-1123")
    ports = port_numbers(container)
    for p in container.get("ports", []):
        c.expect(isinstance(p.get("containerPort"), int) and 0 < p["containerPort"] < 65536, where,
                 f"containerPort {p.get('containerPort')!r} is not a port number")
        c.expect(bool(p.get("name")) and len(p["name"]) <= 15, where,
                 f"port {p.get('containerPort')} needs a name of at most 15 characters")
    for kind in ("readinessProbe", "livenessProbe"):
        check_probe(c, f"{where} {kind}", container.get(kind), ports, kind)
    resources = container.get("resources", {})
    for part in ("requests", "limits"):
        c.expect(all(k in resources.get(part, {}) for k in ("cpu", "memory")), where,
                 f"resources.{part} needs cpu and memory")
    for mount in container.get("volumeMounts", []):
        c.expect(mount.get("name") in volumes, where,
                 f"volumeMount '{mount.get('name')}' names no volume or claim template")
        c.expect(str(mount.get("mountPath", "")).startswith("/"), where, "volumeMount needs an absolute mountPath")
    env = set()
    for var in container.get("env", []):
        env.add(var.get("name"))
        ref = (var.get("valueFrom") or {}).get("configMapKeyRef")
        if ref is not None:
            name = ref.get("name")
            c.expect(name in configmaps, where, f"env {var.get('name')}: ConfigMap '{name}' is not defined")
            c.expect(ref.get("key") in configmaps.get(name, {}), where,
                     f"env {var.get('name')}: ConfigMap '{name}' has no key '{ref.get('key')}'")
        else:
            c.expect("value" in var, where, f"env {var.get('name')} needs a value or valueFrom")
    for arg in container.get("args", []) + container.get("command", []):
        for ref in re.findall(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)", str(arg)):
            c.expect(ref in env, where, f"'{arg}' refers to $({ref}), which env does not define")


def check_workload(c, where, obj, services, configmaps):
    spec = obj.get("spec", {})
    c.expect(isinstance(spec.get("replicas"), int) and spec["replicas"] >= 1, where, "needs replicas >= 1")
    selector = (spec.get("selector") or {}).get("matchLabels") or {}
    template = spec.get("template", {})
    labels = (template.get("metadata") or {}).get("labels") or {}
    c.expect(bool(selector), where, "needs spec.selector.matchLabels")
    c.expect(all(labels.get(k) == v for k, v in selector.items()), where,
             f"selector {selector} does not match the pod labels {labels}")
    volumes = {v.get("name") for v in (template.get("spec") or {}).get("volumes", [])}
    if obj["kind"] == "StatefulSet":
        c.expect(spec.get("serviceName") in services, where,
                 f"serviceName '{spec.get('serviceName')}' names no Service")
        for claim in spec.get("volumeClaimTemplates", []):
            cs = claim.get("spec", {})
            c.expect(bool(cs.get("accessModes")), where, "volumeClaimTemplate needs accessModes")
            c.expect(bool(((cs.get("resources") or {}).get("requests") or {}).get("storage")), where,
                     "volumeClaimTemplate needs resources.requests.storage")
            volumes.add((claim.get("metadata") or {}).get("name"))
    pod = template.get("spec") or {}
    containers = pod.get("containers") or []
    c.expect(bool(containers), where, "pod template needs containers")
    c.expect(isinstance(pod.get("terminationGracePeriodSeconds"), int), where,
             "pod template needs terminationGracePeriodSeconds")
    for container in containers:
        check_container(c, f"{where} container {container.get('name')}", container, volumes, configmaps)
    annotations = (template.get("metadata") or {}).get("annotations") or {}
    c.expect(annotations.get("prometheus.io/scrape") == "true", where, "pod template needs prometheus.io/scrape: \"true\"")
    declared = {p.get("containerPort") for ct in containers for p in ct.get("ports", [])}
    port = annotations.get("prometheus.io/port", "")
    c.expect(port.isdigit() and int(port) in declared, where,
             f"prometheus.io/port '{port}' is not a declared container port")
    c.expect(annotations.get("prometheus.io/path") == "/metrics", where, "pod template needs prometheus.io/path: /metrics")
    return labels, containers


def check(objects):
    c = Checker()
    for where, obj in objects:
        kind = obj.get("kind")
        meta = obj.get("metadata") or {}
        if not c.expect(kind in API_VERSIONS, where, f"kind {kind!r} is not one this check knows"):
            continue
        c.expect(obj.get("apiVersion") == API_VERSIONS[kind], where,
                 f"apiVersion of a {kind} must be {API_VERSIONS[kind]}, got {obj.get('apiVersion')!r}")
        name = str(meta.get("name", ""))
        c.expect(DNS1123.match(name) is not None and len(name) <= 63, where, f"name '{name}' is not a DNS-1123 label")
        c.expect("app.kubernetes.io/name" in (meta.get("labels") or {}), where, "needs the app.kubernetes.io/name label")
    names = [(o["kind"], o["metadata"]["name"]) for _, o in objects if o.get("kind") in API_VERSIONS]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    c.expect(not duplicates, "manifests", f"objects defined twice: {duplicates}")

    # Generated ConfigMaps are referred to by their generator name; a rendered
    # one carries a hash suffix that the references carry too.
    configmaps = {o["metadata"]["name"]: o.get("data") or {} for _, o in objects if o.get("kind") == "ConfigMap"}
    services = {o["metadata"]["name"]: o for _, o in objects if o.get("kind") == "Service"}
    workloads = []
    for where, obj in objects:
        if obj.get("kind") in WORKLOADS:
            labels, containers = check_workload(c, where, obj, services, configmaps)
            workloads.append((obj["metadata"]["name"], labels, containers))

    service_ports = {}
    for name, svc in services.items():
        where = f"Service/{name}"
        spec = svc.get("spec", {})
        selector = spec.get("selector") or {}
        matched = [w for w in workloads if selector and all(w[1].get(k) == v for k, v in selector.items())]
        if c.expect(len(matched) == 1, where,
                    f"selector {selector} matches {len(matched)} workloads ({[w[0] for w in matched]}), not 1"):
            declared = {}
            for container in matched[0][2]:
                declared.update(port_numbers(container))
            for p in spec.get("ports", []):
                target = p.get("targetPort", p.get("port"))
                c.expect(target in declared, where, f"targetPort {target!r} is not declared by {matched[0][0]}")
        c.expect(all(isinstance(p.get("port"), int) and p.get("name") for p in spec.get("ports", [])), where,
                 "every port needs a number and a name")
        service_ports[name] = {p.get("port") for p in spec.get("ports", [])}

    for name, _, containers in workloads:
        for container in containers:
            for arg in container.get("args", []):
                m = re.match(r"^--(routing|fleet|allocation)=([^:]+):(\d+)$", str(arg))
                if m:
                    host, port = m.group(2), int(m.group(3))
                    c.expect(port in service_ports.get(host, set()), f"{name} container {container.get('name')}",
                             f"'{arg}': no Service '{host}' with port {port}")
    return c


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("directory", nargs="?", default="deploy/k8s", help="kustomization directory")
    parser.add_argument("--rendered", help="check this output of `kubectl kustomize` instead")
    args = parser.parse_args()
    try:
        if args.rendered:
            objects = load_rendered(args.rendered)
            c = Checker()
        else:
            c = Checker()
            objects = load_kustomization(args.directory, c)
    except (OSError, yaml.YAMLError) as error:
        print(f"k8s_check: FAILED: {error}", file=sys.stderr)
        return 1
    result = check(objects)
    problems = c.problems + result.problems
    for problem in problems:
        print(f"k8s_check: {problem}")
    source = args.rendered or args.directory
    kinds = sorted({o.get("kind") for _, o in objects})
    print(f"k8s_check: {source}: {len(objects)} objects ({', '.join(kinds)}), "
          f"{c.checks + result.checks} checks, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
