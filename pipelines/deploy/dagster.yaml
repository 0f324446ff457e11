# Nutri-ATLAS on a cluster: the Dagster instance (DAGSTER_HOME/dagster.yaml) of the webserver, the daemon and
# every run pod, for a deployment without the Helm chart (the chart writes the same instance from
# helm/values.yaml). tests/test_deploy.py loads this file with DagsterInstance.from_config against a local
# PostgreSQL.
#
# * storage: runs, event logs and schedules in PostgreSQL (dagster-postgres); credentials only from the
#   environment: DAGSTER_PG_HOST, DAGSTER_PG_PORT, DAGSTER_PG_DB, DAGSTER_PG_USERNAME, DAGSTER_PG_PASSWORD
#   (the run pods get the password from the Secret named in postgres_password_secret).
# * run_coordinator: runs queue in the database and the daemon starts at most max_concurrent_runs at once; a
#   backfill of the ten HealthyFoodSubs splits becomes ten runs, four of them training at a time (each pod
#   asks for 2 cores and 12 GiB: run_k8s_config).
# * run_launcher: K8sRunLauncher, one Kubernetes Job per run, with the project home on the shared volume
#   (PersistentVolumeClaim nutri-atlas-home, ReadWriteMany, mounted at /mnt/nutri-atlas; created by
#   mlflow.yaml) and the environment of ConfigMap nutri-atlas-env (NUTRI_ATLAS_HOME, NUTRI_ATLAS_DATA_DIR,
#   MLFLOW_TRACKING_URI) and Secret nutri-atlas-secrets.
# * compute_logs: step logs on the shared volume, so the webserver reads what a finished pod wrote.
#
# Start (a VM or a pod with this file as $DAGSTER_HOME/dagster.yaml and the env vars set):
#   dagster-webserver -h 0.0.0.0 -p 3000 -w pipelines/deploy/workspace.yaml
#   dagster-daemon run -w pipelines/deploy/workspace.yaml
storage:
  postgres:
    postgres_db:
      hostname: {env: DAGSTER_PG_HOST}
      port: {env: DAGSTER_PG_PORT}
      db_name: {env: DAGSTER_PG_DB}
      username: {env: DAGSTER_PG_USERNAME}
      password: {env: DAGSTER_PG_PASSWORD}
      scheme: postgresql+psycopg2     # SQLAlchemy 2.1 reads a bare postgresql:// as psycopg 3, not installed

run_coordinator:
  module: dagster.core.run_coordinator
  class: QueuedRunCoordinator
  config:
    max_concurrent_runs: 4

run_launcher:
  module: dagster_k8s
  class: K8sRunLauncher
  config:
    instance_config_map: nutri-atlas-dagster-instance
    postgres_password_secret: nutri-atlas-postgres
    dagster_home: /opt/dagster/dagster_home
    service_account_name: nutri-atlas-runs   # a ServiceAccount allowed to create Jobs and read Pods (the chart makes its own)
    job_namespace: {env: DAGSTER_K8S_NAMESPACE}
    load_incluster_config: true
    image_pull_policy: IfNotPresent
    env_config_maps:
      - nutri-atlas-env
    env_secrets:
      - nutri-atlas-secrets
    volumes:
      - name: nutri-atlas-home
        persistentVolumeClaim:
          claimName: nutri-atlas-home
    volume_mounts:
      - name: nutri-atlas-home
        mount_path: /mnt/nutri-atlas
    run_k8s_config:
      container_config:
        resources:
          requests: {cpu: "2", memory: 12Gi}
          limits: {memory: 16Gi}
      job_spec_config:
        ttl_seconds_after_finished: 86400
        backoff_limit: 0

compute_logs:
  module: dagster.core.storage.local_compute_log_manager
  class: LocalComputeLogManager
  config:
    base_dir: {env: DAGSTER_COMPUTE_LOG_DIR}

run_monitoring:
  enabled: true
  max_resume_run_attempts: 0

telemetry:
  enabled: false
