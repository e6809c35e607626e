"""Checks the Kubernetes manifests of deploy/k8s offline, in three layers:

1. schema: every document against the Kubernetes JSON schema of each version given
   (kubernetes-validate, strict: an unknown field is an error), which catches wrong
   types, unknown or misspelt fields and missing required ones;
2. api: the API server's rules that the schema does not carry: its enumerations
   (the schema types `completionMode` or `restartPolicy` as any string, so `Indexd`
   passes it) and the fields that need one another (backoffLimitPerIndex needs an
   Indexed Job and restartPolicy Never, a podFailurePolicy needs Never and
   podReplacementPolicy Failed, limits at least the requests, mounts of volumes that
   exist);
3. sweep: what the sweep Job must be for ckcm-sweep (docs/kubernetes.md): Indexed with
   completions = parallelism, requests and limits, --workers read from the CPU request,
   the restricted security context, a deadline and a TTL, the plan on a ReadWriteMany
   claim defined beside it.

    python .ci/k8s_manifests.py [FILE...]     # default: every deploy/k8s/*.yaml
    python .ci/k8s_manifests.py --self-test   # each layer rejects broken copies

Exit 0 when every file passes, 1 when one does not (each error printed as
`FILE: KIND/NAME: FIELD: RULE [layer]`), 2 on bad usage.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import pathlib
import re
import sys
import tempfile
from collections.abc import Callable, Iterator
from typing import Any

import kubernetes_validate
import yaml

REPO = pathlib.Path(__file__).resolve().parents[1]
# The oldest version the manifests are for (backoffLimitPerIndex and podReplacementPolicy
# are on by default from 1.29) and the newest the validator bundles.
VERSIONS = ("1.29.0", "1.37.0")
SWEEP_USER = 10001
QUANTITY = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(m|k|M|G|T|P|E|Ki|Mi|Gi|Ti|Pi|Ei)?$")
SUFFIX = {
    None: 1.0,
    "m": 1e-3,
    "k": 1e3,
    "M": 1e6,
    "G": 1e9,
    "T": 1e12,
    "P": 1e15,
    "E": 1e18,
    "Ki": 2.0**10,
    "Mi": 2.0**20,
    "Gi": 2.0**30,
    "Ti": 2.0**40,
    "Pi": 2.0**50,
    "Ei": 2.0**60,
}


@dataclasses.dataclass(frozen=True)
class Doc:
    """One YAML document of a manifest file."""

    path: pathlib.Path
    body: dict[str, Any]

    @property
    def name(self) -> str:
        return f"{self.body.get('kind', '?')}/{(self.body.get('metadata') or {}).get('name', '?')}"


@dataclasses.dataclass(frozen=True)
class Problem:
    """A rule a document breaks: which field, the rule, and the layer that found it."""

    doc: Doc
    field: str
    rule: str
    layer: str

    def __str__(self) -> str:
        return f"{self.doc.path}: {self.doc.name}: {self.field}: {self.rule} [{self.layer}]"


def load(paths: list[pathlib.Path]) -> list[Doc]:
    docs = []
    for path in paths:
        for body in yaml.safe_load_all(path.read_text()):
            if body is not None:
                docs.append(Doc(path, body))
    return docs


def quantity(value: Any) -> float | None:
    """A resource quantity (`2`, `500m`, `512Mi`) as a number, None if it is not one."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    match = QUANTITY.match(str(value))
    return float(match.group(1)) * SUFFIX[match.group(2)] if match else None


# -- layer 1: the schema ---------------------------------------------------------------


def schema_problems(doc: Doc, version: str) -> list[Problem]:
    try:
        kubernetes_validate.validate(doc.body, version, strict=True)
    except kubernetes_validate.ValidationError as e:
        field = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in e.absolute_path).lstrip(".")
        return [Problem(doc, field or "(document)", f"{e.message} (Kubernetes {version} schema)", "schema")]
    except (kubernetes_validate.SchemaNotFoundError, kubernetes_validate.VersionNotSupportedError) as e:
        return [Problem(doc, "apiVersion", e.message, "schema")]
    return []


# -- layer 2: the API server's rules ---------------------------------------------------


class Rules:
    """Collects the problems of one document, each under its field path."""

    def __init__(self, doc: Doc, layer: str) -> None:
        self.doc = doc
        self.layer = layer
        self.problems: list[Problem] = []

    def fail(self, field: str, rule: str) -> None:
        self.problems.append(Problem(self.doc, field, rule, self.layer))

    def one_of(self, field: str, value: Any, allowed: tuple[str, ...]) -> None:
        if value is not None and value not in allowed:
            self.fail(field, f"must be one of {', '.join(allowed)}, got {value!r}")

    def at_least(self, field: str, value: Any, low: int) -> None:
        if value is not None and isinstance(value, int) and value < low:
            self.fail(field, f"must be at least {low}, got {value}")


def containers(pod_spec: dict[str, Any]) -> Iterator[tuple[int, dict[str, Any]]]:
    yield from enumerate(pod_spec.get("containers") or [])


def pod_spec_api(rules: Rules, spec: dict[str, Any], at: str, in_job: bool) -> None:
    policies = ("OnFailure", "Never") if in_job else ("Always", "OnFailure", "Never")
    rules.one_of(f"{at}.restartPolicy", spec.get("restartPolicy"), policies)
    seccomp = ("RuntimeDefault", "Localhost", "Unconfined")
    rules.one_of(
        f"{at}.securityContext.seccompProfile.type", dig(spec, "securityContext", "seccompProfile", "type"), seccomp
    )
    volumes = {v.get("name") for v in spec.get("volumes") or []}
    names = [c.get("name") for _, c in containers(spec)]
    for i, c in containers(spec):
        here = f"{at}.containers[{i}]"
        if names.count(c.get("name")) > 1:
            rules.fail(f"{here}.name", f"must be unique among the containers, {c.get('name')!r} is not")
        rules.one_of(f"{here}.imagePullPolicy", c.get("imagePullPolicy"), ("Always", "IfNotPresent", "Never"))
        rules.one_of(
            f"{here}.securityContext.seccompProfile.type", dig(c, "securityContext", "seccompProfile", "type"), seccomp
        )
        for j, mount in enumerate(c.get("volumeMounts") or []):
            if mount.get("name") not in volumes:
                rules.fail(
                    f"{here}.volumeMounts[{j}].name", f"must name a volume of the pod, {mount.get('name')!r} is none"
                )
        resources = c.get("resources") or {}
        for kind in ("requests", "limits"):
            for resource, value in (resources.get(kind) or {}).items():
                if quantity(value) is None:
                    rules.fail(f"{here}.resources.{kind}.{resource}", f"must be a quantity, got {value!r}")
        for resource, value in (resources.get("requests") or {}).items():
            limit = quantity((resources.get("limits") or {}).get(resource))
            request = quantity(value)
            if limit is not None and request is not None and request > limit:
                rules.fail(f"{here}.resources.limits.{resource}", f"must be at least the request {value}")
        for j, env in enumerate(c.get("env") or []):
            ref = dig(env, "valueFrom", "resourceFieldRef")
            if ref is not None:
                allowed = tuple(
                    f"{k}.{r}" for k in ("requests", "limits") for r in ("cpu", "memory", "ephemeral-storage")
                )
                rules.one_of(f"{here}.env[{j}].valueFrom.resourceFieldRef.resource", ref.get("resource"), allowed)
                if ref.get("containerName") not in (None, c.get("name")) and ref.get("containerName") not in names:
                    rules.fail(f"{here}.env[{j}].valueFrom.resourceFieldRef.containerName", "must name a container")


def job_api(rules: Rules, spec: dict[str, Any]) -> None:
    pod = dig(spec, "template", "spec") or {}
    restart = pod.get("restartPolicy")
    rules.one_of("spec.completionMode", spec.get("completionMode"), ("NonIndexed", "Indexed"))
    indexed = spec.get("completionMode") == "Indexed"
    for field, low in (("parallelism", 0), ("completions", 0), ("backoffLimit", 0), ("backoffLimitPerIndex", 0)):
        rules.at_least(f"spec.{field}", spec.get(field), low)
    rules.at_least("spec.activeDeadlineSeconds", spec.get("activeDeadlineSeconds"), 1)
    rules.at_least("spec.ttlSecondsAfterFinished", spec.get("ttlSecondsAfterFinished"), 0)
    if indexed and spec.get("completions") is None:
        rules.fail("spec.completions", "is required when completionMode is Indexed")
    if spec.get("backoffLimitPerIndex") is not None:
        if not indexed:
            rules.fail("spec.backoffLimitPerIndex", "can only be set when completionMode is Indexed")
        if restart != "Never":
            rules.fail("spec.backoffLimitPerIndex", f"needs the pod's restartPolicy Never, got {restart!r}")
    if spec.get("maxFailedIndexes") is not None:
        if spec.get("backoffLimitPerIndex") is None:
            rules.fail("spec.maxFailedIndexes", "can only be set when backoffLimitPerIndex is set")
        if isinstance(spec.get("completions"), int) and spec["maxFailedIndexes"] > spec["completions"]:
            rules.fail("spec.maxFailedIndexes", f"must be at most completions ({spec['completions']})")
    rules.one_of("spec.podReplacementPolicy", spec.get("podReplacementPolicy"), ("TerminatingOrFailed", "Failed"))
    failure_policy = spec.get("podFailurePolicy")
    if failure_policy is not None:
        if restart != "Never":
            rules.fail("spec.podFailurePolicy", f"needs the pod's restartPolicy Never, got {restart!r}")
        if spec.get("podReplacementPolicy") not in (None, "Failed"):
            rules.fail("spec.podReplacementPolicy", "must be Failed when a podFailurePolicy is set")
        names = {c.get("name") for _, c in containers(pod)}
        for i, rule in enumerate(failure_policy.get("rules") or []):
            here = f"spec.podFailurePolicy.rules[{i}]"
            rules.one_of(f"{here}.action", rule.get("action"), ("FailJob", "FailIndex", "Ignore", "Count"))
            if rule.get("action") == "FailIndex" and spec.get("backoffLimitPerIndex") is None:
                rules.fail(f"{here}.action", "FailIndex needs backoffLimitPerIndex")
            if ("onExitCodes" in rule) == ("onPodConditions" in rule):
                rules.fail(here, "must have exactly one of onExitCodes and onPodConditions")
            codes = rule.get("onExitCodes")
            if codes is not None:
                rules.one_of(f"{here}.onExitCodes.operator", codes.get("operator"), ("In", "NotIn"))
                if codes.get("containerName") not in (None, *names):
                    rules.fail(
                        f"{here}.onExitCodes.containerName",
                        f"must name a container, {codes.get('containerName')!r} is none",
                    )
                if codes.get("operator") == "In" and 0 in (codes.get("values") or []):
                    rules.fail(f"{here}.onExitCodes.values", "must not contain 0 with the operator In")
    pod_spec_api(rules, pod, "spec.template.spec", in_job=True)


def api_problems(doc: Doc) -> list[Problem]:
    rules = Rules(doc, "api")
    kind, spec = doc.body.get("kind"), doc.body.get("spec") or {}
    if kind == "Job":
        job_api(rules, spec)
    elif kind == "Pod":
        pod_spec_api(rules, spec, "spec", in_job=False)
    elif kind == "PersistentVolumeClaim":
        modes = ("ReadWriteOnce", "ReadOnlyMany", "ReadWriteMany", "ReadWriteOncePod")
        for i, mode in enumerate(spec.get("accessModes") or []):
            rules.one_of(f"spec.accessModes[{i}]", mode, modes)
        storage = dig(spec, "resources", "requests", "storage")
        if quantity(storage) is None:
            rules.fail("spec.resources.requests.storage", f"must be a quantity, got {storage!r}")
    return rules.problems


# -- layer 3: the sweep's own rules ----------------------------------------------------


def hardened(rules: Rules, pod: dict[str, Any], at: str) -> None:
    """The restricted Pod Security profile, and the image's user."""
    if pod.get("automountServiceAccountToken") is not False:
        rules.fail(f"{at}.automountServiceAccountToken", "must be false (the pod calls no Kubernetes API)")
    pod_context = pod.get("securityContext") or {}
    for i, c in containers(pod):
        here = f"{at}.containers[{i}].securityContext"
        context = c.get("securityContext") or {}
        # The container's setting wins over the pod's.
        non_root = context.get("runAsNonRoot", pod_context.get("runAsNonRoot"))
        user = context.get("runAsUser", pod_context.get("runAsUser"))
        if non_root is not True:
            rules.fail(f"{here}.runAsNonRoot", "must be true")
        if user != SWEEP_USER:
            rules.fail(f"{here}.runAsUser", f"must be {SWEEP_USER}, the image's user ckcm, got {user!r}")
        if context.get("readOnlyRootFilesystem") is not True:
            rules.fail(f"{here}.readOnlyRootFilesystem", "must be true")
        if context.get("allowPrivilegeEscalation") is not False:
            rules.fail(f"{here}.allowPrivilegeEscalation", "must be false")
        if context.get("privileged"):
            rules.fail(f"{here}.privileged", "must not be true")
        capabilities = context.get("capabilities") or {}
        if "ALL" not in (capabilities.get("drop") or []):
            rules.fail(f"{here}.capabilities.drop", "must contain ALL")
        if capabilities.get("add"):
            rules.fail(f"{here}.capabilities.add", f"must be empty, got {capabilities['add']}")
        seccomp = dig(context, "seccompProfile", "type") or dig(pod_context, "seccompProfile", "type")
        if seccomp != "RuntimeDefault":
            rules.fail(f"{here}.seccompProfile.type", f"must be RuntimeDefault, got {seccomp!r}")
        resources = c.get("resources") or {}
        for kind in ("requests", "limits"):
            for resource in ("cpu", "memory"):
                if (resources.get(kind) or {}).get(resource) is None:
                    rules.fail(f"{at}.containers[{i}].resources.{kind}.{resource}", "must be set")


def option(args: list[Any], name: str) -> Any:
    """The value after `name` in an argument list (`--plan FILE` or `--plan=FILE`)."""
    for i, arg in enumerate(args):
        if arg == name and i + 1 < len(args):
            return args[i + 1]
        if isinstance(arg, str) and arg.startswith(name + "="):
            return arg[len(name) + 1 :]
    return None


def sweep_job(rules: Rules, spec: dict[str, Any], claims: dict[str, Doc]) -> None:
    pod = dig(spec, "template", "spec") or {}
    if spec.get("completionMode") != "Indexed":
        rules.fail("spec.completionMode", "must be Indexed (pod I runs shard I, from JOB_COMPLETION_INDEX)")
    if spec.get("completions") != spec.get("parallelism"):
        rules.fail("spec.parallelism", f"must equal completions ({spec.get('completions')}), the plan's shard count")
    for field in ("activeDeadlineSeconds", "ttlSecondsAfterFinished", "backoffLimitPerIndex"):
        if spec.get(field) is None:
            rules.fail(f"spec.{field}", "must be set")
    if pod.get("restartPolicy") != "Never":
        rules.fail("spec.template.spec.restartPolicy", "must be Never (a failed shard is retried in a new pod)")
    hardened(rules, pod, "spec.template.spec")
    volumes = {v.get("name"): v for v in pod.get("volumes") or []}
    for i, c in containers(pod):
        if (c.get("command") or [None])[0] != "ckcm-sweep":
            continue
        here = f"spec.template.spec.containers[{i}]"
        args = [str(a) for a in c.get("args") or []]
        env = {e.get("name"): e for e in c.get("env") or []}
        for arg in args:
            for ref in re.findall(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)", arg):
                if ref not in env:
                    rules.fail(
                        f"{here}.args", f"$({ref}) names no env of the container (it would reach ckcm-sweep as text)"
                    )
        workers = option(args, "--workers")
        cpu = quantity(dig(c, "resources", "requests", "cpu"))
        if cpu is None or cpu != int(cpu) or cpu < 1:
            rules.fail(f"{here}.resources.requests.cpu", f"must be whole cores (one worker each), got {cpu}")
        reference = re.fullmatch(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)", workers or "")
        if reference:
            ref = dig(env.get(reference.group(1)) or {}, "valueFrom", "resourceFieldRef") or {}
            if ref.get("resource") != "requests.cpu" or str(ref.get("divisor", "1")) != "1":
                rules.fail(
                    f"{here}.env",
                    f"{reference.group(1)} (--workers) must be the resourceFieldRef requests.cpu, divisor 1",
                )
        elif workers is None or cpu is None or quantity(workers) != cpu:
            rules.fail(f"{here}.args", f"--workers must be the CPU request ({cpu}), got {workers!r}")
        plan = option(args, "--plan")
        mounts = [
            m for m in c.get("volumeMounts") or [] if plan and plan.startswith(m.get("mountPath", "").rstrip("/") + "/")
        ]
        if not mounts:
            rules.fail(f"{here}.args", f"--plan {plan!r} must be on a mounted volume")
            continue
        claim = dig(volumes.get(mounts[0].get("name")) or {}, "persistentVolumeClaim", "claimName")
        if claim is None:
            rules.fail(f"{here}.volumeMounts", f"{mounts[0].get('mountPath')} must be a PersistentVolumeClaim")
        elif claim not in claims:
            rules.fail(f"{here}.volumeMounts", f"the claim {claim!r} is defined in none of the files")
        elif "ReadWriteMany" not in (dig(claims[claim].body, "spec", "accessModes") or []):
            rules.fail(
                f"{here}.volumeMounts", f"the claim {claim!r} must be ReadWriteMany (pods on several nodes write)"
            )


def sweep_problems(doc: Doc, claims: dict[str, Doc]) -> list[Problem]:
    rules = Rules(doc, "sweep")
    kind, spec = doc.body.get("kind"), doc.body.get("spec") or {}
    if kind == "Job":
        sweep_job(rules, spec, claims)
    elif kind == "Pod":
        hardened(rules, spec, "spec")
    return rules.problems


def dig(value: Any, *keys: str) -> Any:
    for key in keys:
        if not isinstance(value, dict):
            return None
        value = value.get(key)
    return value


def check(paths: list[pathlib.Path], versions: tuple[str, ...] = VERSIONS) -> list[Problem]:
    docs = load(paths)
    claims = {dig(d.body, "metadata", "name"): d for d in docs if d.body.get("kind") == "PersistentVolumeClaim"}
    problems: list[Problem] = []
    for doc in docs:
        for version in versions:
            problems += schema_problems(doc, version)
        problems += api_problems(doc)
        problems += sweep_problems(doc, claims)
    return problems


# -- the self-test ---------------------------------------------------------------------

Mutation = Callable[[dict[str, Any]], None]


def job(docs: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    return next(d for ds in docs.values() for d in ds if d["kind"] == "Job")


def sweep_container(docs: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    return job(docs)["spec"]["template"]["spec"]["containers"][0]


def claim(docs: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    return next(d for ds in docs.values() for d in ds if d["kind"] == "PersistentVolumeClaim")


# (what is broken, how, the field the check must name, the layer that must find it)
MUTATIONS: list[tuple[str, Callable[[dict[str, list[dict[str, Any]]]], None], str, str]] = [
    ("completionMode misspelt", lambda d: job(d)["spec"].update(completionMode="Indexd"), "spec.completionMode", "api"),
    (
        "a string where an integer goes",
        lambda d: job(d)["spec"].update(completions="four"),
        "spec.completions",
        "schema",
    ),
    ("an unknown field", lambda d: job(d)["spec"].update(backofLimitPerIndex=2), "spec", "schema"),
    (
        "a boolean as a string",
        lambda d: sweep_container(d)["securityContext"].update(allowPrivilegeEscalation="no"),
        "spec.template.spec.containers[0].securityContext.allowPrivilegeEscalation",
        "schema",
    ),
    (
        "OnFailure with backoffLimitPerIndex",
        lambda d: job(d)["spec"]["template"]["spec"].update(restartPolicy="OnFailure"),
        "spec.backoffLimitPerIndex",
        "api",
    ),
    (
        "TerminatingOrFailed with a podFailurePolicy",
        lambda d: job(d)["spec"].update(podReplacementPolicy="TerminatingOrFailed"),
        "spec.podReplacementPolicy",
        "api",
    ),
    (
        "a memory limit below the request",
        lambda d: sweep_container(d)["resources"]["limits"].update(memory="256Mi"),
        "spec.template.spec.containers[0].resources.limits.memory",
        "api",
    ),
    (
        "a mount of no volume",
        lambda d: sweep_container(d)["volumeMounts"][0].update(name="plans"),
        "spec.template.spec.containers[0].volumeMounts[0].name",
        "api",
    ),
    (
        "an access mode misspelt",
        lambda d: claim(d)["spec"].update(accessModes=["ReadWriteMny"]),
        "spec.accessModes[0]",
        "api",
    ),
    ("parallelism below completions", lambda d: job(d)["spec"].update(parallelism=3), "spec.parallelism", "sweep"),
    (
        "root allowed",
        lambda d: sweep_container(d)["securityContext"].update(runAsNonRoot=False),
        "spec.template.spec.containers[0].securityContext.runAsNonRoot",
        "sweep",
    ),
    (
        "no CPU limit",
        lambda d: sweep_container(d)["resources"]["limits"].pop("cpu"),
        "spec.template.spec.containers[0].resources.limits.cpu",
        "sweep",
    ),
    (
        "--workers from the memory request",
        lambda d: sweep_container(d)["env"][0]["valueFrom"]["resourceFieldRef"].update(resource="requests.memory"),
        "spec.template.spec.containers[0].env",
        "sweep",
    ),
    (
        "a volume only one node can write",
        lambda d: claim(d)["spec"].update(accessModes=["ReadWriteOnce"]),
        "spec.template.spec.containers[0].volumeMounts",
        "sweep",
    ),
    ("no deadline", lambda d: job(d)["spec"].pop("activeDeadlineSeconds"), "spec.activeDeadlineSeconds", "sweep"),
]


def write(docs: dict[str, list[dict[str, Any]]], into: pathlib.Path) -> list[pathlib.Path]:
    paths = []
    for name, bodies in docs.items():
        path = into / name
        path.write_text(yaml.safe_dump_all(bodies, sort_keys=False))
        paths.append(path)
    return paths


def self_test(paths: list[pathlib.Path]) -> int:
    """Every mutation of the manifests must be rejected, naming its field, by the layer
    meant to find it; the unmutated copies must pass. Returns the failures."""
    original = {p.name: [d.body for d in load([p])] for p in paths}
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        copies = write(copy.deepcopy(original), pathlib.Path(tmp))
        problems = check(copies)
        if problems:
            failures += 1
            print("FAIL the unmutated copies do not pass:", *problems, sep="\n  ")
        for what, mutate, field, layer in MUTATIONS:
            docs = copy.deepcopy(original)
            mutate(docs)
            for path in pathlib.Path(tmp).iterdir():
                path.unlink()
            found = check(write(docs, pathlib.Path(tmp)))
            hits = [p for p in found if p.field == field and p.layer == layer]
            if hits:
                print(f"ok   {what}: {hits[0].field}: {hits[0].rule} [{layer}]")
            else:
                failures += 1
                print(
                    f"FAIL {what}: expected {field} [{layer}], got:",
                    *([str(p) for p in found] or ["nothing"]),
                    sep="\n  ",
                )
    passed = len(MUTATIONS) + 1 - failures
    print(f"k8s manifest self-test: {passed} passed, {failures} failed")
    return failures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", type=pathlib.Path, help="manifests (default: deploy/k8s/*.yaml)")
    parser.add_argument("--self-test", action="store_true", help="check that broken copies are rejected")
    args = parser.parse_args()
    paths = args.files or sorted((REPO / "deploy" / "k8s").glob("*.yaml"))
    if not paths:
        parser.error("no manifests found in deploy/k8s")
    if args.self_test:
        return 1 if self_test(paths) else 0
    problems = check(paths)
    for problem in problems:
        print(problem)
    docs = load(paths)
    if problems:
        print(f"{len(problems)} problems in {len(paths)} files")
        return 1
    shown = ", ".join(f"{d.path.name}: {d.name}" for d in docs)
    versions = " and ".join(VERSIONS)
    print(f"{len(docs)} documents valid (Kubernetes {versions} schemas, strict; API and sweep rules): {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
