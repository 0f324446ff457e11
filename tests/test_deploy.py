"""The cluster configuration under pipelines/deploy/, tested as far as one machine allows: the instance file
loads against a real PostgreSQL (started here from Debian's server package in a temporary folder) with its
K8sRunLauncher built from it; that PostgreSQL backs partitioned benchmark runs end to end; MLflow runs as a
tracking server on it; the Helm values, manifests and run config agree with each other and with the code
location they point at."""
from __future__ import annotations

import glob
import json
import os
import pwd
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import yaml
from dagster import AssetKey, DagsterInstance, materialize

from runtime.config import REPO_ROOT

DEPLOY = REPO_ROOT / "pipelines" / "deploy"
PG_ENV = ("DAGSTER_PG_HOST", "DAGSTER_PG_PORT", "DAGSTER_PG_DB", "DAGSTER_PG_USERNAME", "DAGSTER_PG_PASSWORD")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pg_bin() -> Path:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"), key=lambda p: int(Path(p).parts[4]))
    if not found:
        pytest.fail("no PostgreSQL server under /usr/lib/postgresql/*/bin: `make test` installs it "
                    "(apt-get install postgresql)")
    return Path(found[-1]).parent


class LocalPostgres:
    """A throwaway PostgreSQL cluster: initdb in a temporary folder, started on a free port (as the
    ``postgres`` user when run as root: the server refuses root), trust authentication on 127.0.0.1."""

    def __init__(self) -> None:
        self.bin = _pg_bin()
        self.root = Path(tempfile.mkdtemp(prefix="nutri-atlas-pg-"))
        self.data = self.root / "data"
        self.port = _free_port()
        self.user = "dagster"
        self._as: list[str] = []
        if os.geteuid() == 0:
            pw = pwd.getpwnam("postgres")              # made by Debian's package
            os.chown(self.root, pw.pw_uid, pw.pw_gid)
            self._as = ["runuser", "-u", "postgres", "--"]

    def _run(self, *cmd: str) -> None:
        subprocess.run([*self._as, *cmd], check=True, capture_output=True, text=True, timeout=60)

    def start(self) -> "LocalPostgres":
        self._run(str(self.bin / "initdb"), "-D", str(self.data), "-A", "trust", "-U", self.user, "-E", "UTF8",
                  "--no-sync")
        opts = f"-p {self.port} -k {self.root} -c listen_addresses=127.0.0.1 -c fsync=off"
        self._run(str(self.bin / "pg_ctl"), "-D", str(self.data), "-o", opts, "-l", str(self.root / "log"), "-w",
                  "start")
        return self

    def create_db(self, name: str) -> None:
        import psycopg2

        con = psycopg2.connect(host="127.0.0.1", port=self.port, user=self.user, dbname="postgres")
        con.autocommit = True
        with con.cursor() as cur:
            cur.execute(f'create database "{name}"')
        con.close()

    def stop(self) -> None:
        try:
            self._run(str(self.bin / "pg_ctl"), "-D", str(self.data), "-m", "fast", "-w", "stop")
        finally:
            shutil.rmtree(self.root, ignore_errors=True)


@pytest.fixture(scope="module")
def postgres():
    pg = LocalPostgres().start()
    try:
        yield pg
    finally:
        pg.stop()


@pytest.fixture
def pg_env(postgres, monkeypatch):
    """The instance file's variables pointing at a fresh database of the local server."""
    db = f"dagster_{time.time_ns()}"
    postgres.create_db(db)
    for k, v in zip(PG_ENV, ("127.0.0.1", str(postgres.port), db, postgres.user, "unused-with-trust")):
        monkeypatch.setenv(k, v)
    return db


def _load_yaml(name: str):
    return yaml.safe_load((DEPLOY / name).read_text())


def test_cluster_instance_file_loads_with_postgres_storage_and_the_k8s_launcher(pg_env, tmp_path, monkeypatch):
    import dagster_k8s.launcher as launcher
    from dagster._core.errors import DagsterInvalidConfigError
    from dagster_k8s import K8sRunLauncher
    from dagster_postgres import PostgresEventLogStorage, PostgresRunStorage

    loaded = {}
    monkeypatch.setattr(launcher, "load_kubernetes_config", lambda **kw: loaded.update(kw))   # no cluster here
    monkeypatch.setenv("DAGSTER_K8S_NAMESPACE", "nutri-atlas")
    monkeypatch.setenv("DAGSTER_COMPUTE_LOG_DIR", str(tmp_path / "logs"))
    shutil.copy(DEPLOY / "dagster.yaml", tmp_path / "dagster.yaml")
    with DagsterInstance.from_config(str(tmp_path)) as instance:
        assert isinstance(instance.run_storage, PostgresRunStorage)
        assert isinstance(instance.event_log_storage, PostgresEventLogStorage)
        assert instance.get_runs() == []                             # the schema was created on the server
        rl = instance.run_launcher
        assert isinstance(rl, K8sRunLauncher) and loaded["load_incluster_config"] is True
        assert rl._service_account_name == "nutri-atlas-runs"
        assert rl.job_namespace == "nutri-atlas" and rl.instance_config_map == "nutri-atlas-dagster-instance"
        assert rl.volumes[0]["persistentVolumeClaim"]["claimName"] == "nutri-atlas-home"
        assert rl.volume_mounts[0]["mount_path"] == "/mnt/nutri-atlas"
        assert instance.run_coordinator.get_run_queue_config().max_concurrent_runs == 4
    # a wrong key, and a missing credential, are refused with their names
    bad = yaml.safe_load((DEPLOY / "dagster.yaml").read_text())
    db = bad["storage"]["postgres"]["postgres_db"]
    db["hostnam"] = db.pop("hostname")
    (tmp_path / "dagster.yaml").write_text(yaml.safe_dump(bad))
    with pytest.raises(DagsterInvalidConfigError, match="hostnam"):
        DagsterInstance.from_config(str(tmp_path))
    bad = yaml.safe_load((DEPLOY / "dagster.yaml").read_text())
    bad["run_launcher"]["config"]["volumes"] = "nutri-atlas-home"
    (tmp_path / "dagster.yaml").write_text(yaml.safe_dump(bad))
    with pytest.raises(DagsterInvalidConfigError, match="volumes"):
        DagsterInstance.from_config(str(tmp_path)).run_launcher          # built when first used
    shutil.copy(DEPLOY / "dagster.yaml", tmp_path / "dagster.yaml")
    monkeypatch.delenv("DAGSTER_PG_PASSWORD")
    with pytest.raises(Exception, match="DAGSTER_PG_PASSWORD"):
        DagsterInstance.from_config(str(tmp_path))


@pytest.fixture(scope="module")
def subs_home(tmp_path_factory, encoder):
    from tests.partitions_fixture import write_partitions_home

    return write_partitions_home(tmp_path_factory.mktemp("deploy"), encoder)


def test_postgres_backs_partitioned_benchmark_runs_end_to_end(pg_env, subs_home, tmp_path):
    """The instance file's storage (same database settings) with the default launcher: HealthyFoodSubs split
    partitions, each its own run, and the merge, recorded in PostgreSQL and read back by a second instance."""
    from assets.benchmarks import definitions as bench
    from resources import ArtifactStore, DataSources, MlflowTracker

    home, data, _ = subs_home
    (tmp_path / "dagster.yaml").write_text(yaml.safe_dump({"storage": _load_yaml("dagster.yaml")["storage"]}))
    resources = {"data": DataSources(data_dir=str(data)), "store": ArtifactStore(home=str(home)),
                 "tracker": MlflowTracker(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")}
    cfg = {"ops": {"healthyfoodsubs_split": {"config": {"epochs": 2, "device": "cpu"}}}}
    with DagsterInstance.from_config(str(tmp_path)) as instance:
        for k in ("0", "1"):
            assert materialize([bench.healthyfoodsubs_split], partition_key=k, instance=instance,
                               resources=resources, run_config=cfg).success
        merged = materialize([bench.healthyfoodsubs, bench.benchmark_checks[0]], instance=instance,
                             resources=resources, run_config={"ops": {"healthyfoodsubs": {"config": {"seeds": [0, 1]}}}})
        assert merged.success
    with DagsterInstance.from_config(str(tmp_path)) as again:              # what the server holds
        assert again.get_materialized_partitions(AssetKey("healthyfoodsubs_split")) == {"0", "1"}
        runs = again.get_runs()
        assert sorted(r.tags.get("dagster/partition") for r in runs if r.tags.get("dagster/partition")) == ["0", "1"]
        rec = again.fetch_materializations(AssetKey("healthyfoodsubs"), limit=1).records[0]
        assert rec.asset_materialization.metadata["splits"].value == 2
        report = json.loads(Path(rec.asset_materialization.metadata["report"].value).read_text())
        assert report["seeds"] == [0, 1]


@pytest.mark.slow
def test_mlflow_tracking_server_on_postgres_records_an_asset_run(postgres, tmp_path):
    """``mlflow server`` as mlflow.yaml starts it (run store in PostgreSQL, served artifact store), and the
    project's tracker logging to it over HTTP. Slow (about 35 s: MLflow migrates a fresh PostgreSQL schema at
    start): ``make test-slow``."""
    import mlflow

    from resources import MlflowTracker

    postgres.create_db("mlflow")
    port = _free_port()
    store = f"postgresql+psycopg2://{postgres.user}@127.0.0.1:{postgres.port}/mlflow"
    server = subprocess.Popen([sys.executable, "-m", "mlflow", "server", "--host", "127.0.0.1", "--port", str(port),
                               "--backend-store-uri", store, "--artifacts-destination", str(tmp_path / "artifacts"),
                               "--serve-artifacts", "--workers", "1"],
                              stdout=subprocess.DEVNULL, stderr=open(tmp_path / "mlflow.log", "w"))
    try:
        uri = f"http://127.0.0.1:{port}"
        deadline = time.time() + 90
        import httpx

        while True:
            try:
                if httpx.get(f"{uri}/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.time() > deadline or server.poll() is not None:
                pytest.fail(f"mlflow server did not start: {(tmp_path / 'mlflow.log').read_text()[-2000:]}")
            time.sleep(0.5)
        tracker = MlflowTracker(tracking_uri=uri, experiment="deploy-test")
        with tracker.start("healthyfoodsubs", tags={"dagster.asset_key": "healthyfoodsubs"}) as ml:
            ml.log_metric("leak_free_Hybrid_MAP", 0.196)
            run_id = ml.active_run().info.run_id
        got = mlflow.MlflowClient(uri).get_run(run_id)
        assert got.data.metrics["leak_free_Hybrid_MAP"] == pytest.approx(0.196)
        assert got.data.tags["dagster.asset_key"] == "healthyfoodsubs"
    finally:
        server.terminate()
        server.wait(timeout=20)


def test_helm_values_manifests_and_instance_file_agree():
    values = _load_yaml("helm/values.yaml")
    instance = _load_yaml("dagster.yaml")["run_launcher"]["config"]
    manifests = {d["kind"]: d for d in yaml.safe_load_all((DEPLOY / "mlflow.yaml").read_text())}
    claim, mount = "nutri-atlas-home", "/mnt/nutri-atlas"
    assert manifests["PersistentVolumeClaim"]["metadata"]["name"] == claim
    assert manifests["PersistentVolumeClaim"]["spec"]["accessModes"] == ["ReadWriteMany"]
    user = values["dagster-user-deployments"]["deployments"][0]
    k8s = values["runLauncher"]["config"]["k8sRunLauncher"]
    assert values["runLauncher"]["type"] == "K8sRunLauncher"
    for holder in (user, k8s, values["dagsterWebserver"]):
        assert holder["volumes"][0]["persistentVolumeClaim"]["claimName"] == claim
        assert holder["volumeMounts"][0]["mountPath"] == mount
    assert instance["volumes"][0]["persistentVolumeClaim"]["claimName"] == claim
    assert instance["volume_mounts"][0]["mount_path"] == mount
    mlflow_pod = manifests["Deployment"]["spec"]["template"]["spec"]
    assert mlflow_pod["volumes"][0]["persistentVolumeClaim"]["claimName"] == claim
    assert mlflow_pod["containers"][0]["volumeMounts"][0]["mountPath"] == mount
    env = manifests["ConfigMap"]["data"]
    assert manifests["ConfigMap"]["metadata"]["name"] in instance["env_config_maps"]
    assert [c["name"] for c in k8s["envConfigMaps"]] == instance["env_config_maps"]
    assert [c["name"] for c in k8s["envSecrets"]] == instance["env_secrets"]
    assert all(env[k].startswith(mount) for k in ("NUTRI_ATLAS_HOME", "NUTRI_ATLAS_DATA_DIR", "DAGSTER_COMPUTE_LOG_DIR"))
    svc = manifests["Service"]
    assert env["MLFLOW_TRACKING_URI"] == f"http://{svc['metadata']['name']}:{svc['spec']['ports'][0]['port']}"
    assert values["global"]["postgresqlSecretName"] == instance["postgres_password_secret"]
    assert values["postgresql"]["enabled"] is False and values["postgresql"]["postgresqlHost"]
    # the same pod resources for a run, however it is deployed
    assert k8s["runK8sConfig"]["containerConfig"] == instance["run_k8s_config"]["container_config"]
    assert values["dagsterDaemon"]["runCoordinator"]["config"]["queuedRunCoordinator"]["maxConcurrentRuns"] == \
        _load_yaml("dagster.yaml")["run_coordinator"]["config"]["max_concurrent_runs"]
    # the code server and the workspace load the cluster code location
    module = user["dagsterApiGrpcArgs"][user["dagsterApiGrpcArgs"].index("-m") + 1]
    assert module == _load_yaml("workspace.yaml")["load_from"][0]["python_module"]["module_name"]
    assert module == "pipelines.deploy.definitions"


def test_cluster_code_location_runs_splits_on_the_k8s_executor(monkeypatch):
    from dagster import DefaultSensorStatus, validate_run_config
    from dagster_k8s import k8s_job_executor

    from pipelines.deploy.definitions import defs

    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://nutri-atlas-mlflow:5000")
    repo = defs.get_repository_def()
    job = repo.get_job("healthyfoodsubs_splits_job")
    assert job.executor_def is k8s_job_executor
    run_config = _load_yaml("k8s_executor.yaml")
    resolved = validate_run_config(job, run_config)
    assert resolved["execution"]["k8s"]["max_concurrent"] == 10
    assert resolved["execution"]["k8s"]["volumes"][0]["persistentVolumeClaim"]["claimName"] == "nutri-atlas-home"
    assert resolved["ops"]["healthyfoodsubs_split_step"]["config"]["epochs"] == 90
    bad = {**run_config, "execution": {"config": {**run_config["execution"]["config"], "max_concurent": 2}}}
    with pytest.raises(Exception, match="max_concurent"):
        validate_run_config(job, bad)
    sensors = {s.name: s for s in repo.sensor_defs}
    assert sensors["benchmarks_rerun_sensor"].default_status == DefaultSensorStatus.RUNNING
    assert sensors["benchmarks_merge_sensor"].default_status == DefaultSensorStatus.RUNNING
    tracker = defs.resources["tracker"]
    assert tracker.tracking_uri.get_value() == "http://nutri-atlas-mlflow:5000"
    assert {j.name for j in repo.get_all_jobs()} >= {"main_job", "benchmarks_job", "healthyfoodsubs_split_job"}
