"""The cluster code location: the project's definitions with the choices of a Kubernetes deployment.

Loaded by the code server of ``helm/values.yaml`` (``dagster api grpc -m pipelines.deploy.definitions``) or
by ``workspace.yaml`` beside this file. Against ``pipelines/definitions.py`` it changes three things:

* ``healthyfoodsubs_splits_job`` runs on dagster-k8s' ``k8s_job_executor``: each split step is its own pod
  (run config: ``k8s_executor.yaml``). The per-partition path (a backfill of ``healthyfoodsubs_split``) needs
  no change: the K8sRunLauncher of the instance already gives every run its own pod.
* MLflow is the tracking server named by ``MLFLOW_TRACKING_URI`` (ConfigMap ``nutri-atlas-env``), not the
  sqlite file under the home.
* ``benchmarks_rerun_sensor`` and ``llm_models_sensor`` are on: a changed knowledge base or GAT re-runs the
  benchmarks below it, a new model in the models folder is profiled.

The project home and the data directory come from ``NUTRI_ATLAS_HOME`` / ``NUTRI_ATLAS_DATA_DIR``, both on the
shared volume.
"""
from dagster import DefaultSensorStatus, Definitions, EnvVar
from dagster_k8s import k8s_job_executor

from pipelines import definitions as local
from pipelines.automation import automation_sensors, llm_models_sensor
from pipelines.parallel import JOB, splits_job
from resources import MlflowTracker

healthyfoodsubs_splits_job = splits_job(k8s_job_executor)

resources = {**local.resources, "tracker": MlflowTracker(tracking_uri=EnvVar("MLFLOW_TRACKING_URI"))}

defs = Definitions(assets=local.all_assets, asset_checks=local.all_checks,
                   jobs=[*(j for j in local.jobs if j.name != JOB), healthyfoodsubs_splits_job],
                   schedules=local.benchmarks_schedules,
                   sensors=[*automation_sensors(local.all_assets, rerun_status=DefaultSensorStatus.RUNNING),
                            *([llm_models_sensor(DefaultSensorStatus.RUNNING)]
                              if any(s.name == "llm_models_sensor" for s in local.sensors) else [])],
                   resources=resources)
