# Nutri-ATLAS on Kubernetes with the official Dagster Helm chart (chart version = dagster 1.13.28).
#
# What it deploys: the webserver, the daemon (schedules, sensors, the run queue), one code server running
# `dagster api grpc -m pipelines.deploy.definitions` from the project image, and runs as Kubernetes Jobs
# (K8sRunLauncher) with the project home on the shared volume. PostgreSQL is external (the chart's own is
# disabled); MLflow and the shared volume come from ../mlflow.yaml. The instance it writes is the one of
# ../dagster.yaml (same database, launcher, volume, ConfigMap and Secrets).
#
# Start:
#   docker build -t REGISTRY/nutri-atlas:0.1.0 . && docker push REGISTRY/nutri-atlas:0.1.0   # image with `pip install -e .[deploy]`
#   kubectl create namespace nutri-atlas
#   kubectl -n nutri-atlas create secret generic nutri-atlas-postgres --from-literal=postgresql-password=...
#   kubectl -n nutri-atlas create secret generic nutri-atlas-secrets --from-literal=MLFLOW_BACKEND_STORE_URI=postgresql://...
#   kubectl -n nutri-atlas apply -f pipelines/deploy/mlflow.yaml            # shared volume, env ConfigMap, MLflow
#   helm repo add dagster https://dagster-io.github.io/helm && helm repo update
#   helm upgrade --install nutri-atlas dagster/dagster --version 1.13.28 -n nutri-atlas \
#     -f pipelines/deploy/helm/values.yaml --set dagster-user-deployments.deployments[0].image.repository=REGISTRY/nutri-atlas
#   kubectl -n nutri-atlas port-forward svc/nutri-atlas-dagster-webserver 3000:80
# Then backfill healthyfoodsubs_split (all ten partitions) from the UI, or let the weekly schedules run.
global:
  postgresqlSecretName: nutri-atlas-postgres    # key postgresql-password; the pods get it as DAGSTER_PG_PASSWORD

generatePostgresqlPasswordSecret: false

postgresql:
  enabled: false                                # an external PostgreSQL (managed, or its own release)
  postgresqlHost: nutri-atlas-postgres
  postgresqlUsername: dagster
  postgresqlDatabase: dagster
  service:
    port: 5432

dagsterWebserver:
  replicaCount: 1
  envConfigMaps:
    - name: nutri-atlas-env
  volumes:
    - name: nutri-atlas-home
      persistentVolumeClaim:
        claimName: nutri-atlas-home
  volumeMounts:
    - name: nutri-atlas-home
      mountPath: /mnt/nutri-atlas

dagster-user-deployments:
  enabled: true
  deployments:
    - name: nutri-atlas
      image:
        repository: registry.example.org/nutri-atlas
        tag: "0.1.0"
        pullPolicy: IfNotPresent
      dagsterApiGrpcArgs: ["-m", "pipelines.deploy.definitions"]
      port: 3030
      includeConfigInLaunchedRuns:
        enabled: true                           # run pods get this env, these volumes and mounts
      envConfigMaps:
        - name: nutri-atlas-env
      envSecrets:
        - name: nutri-atlas-secrets
      volumes:
        - name: nutri-atlas-home
          persistentVolumeClaim:
            claimName: nutri-atlas-home
      volumeMounts:
        - name: nutri-atlas-home
          mountPath: /mnt/nutri-atlas
      resources:
        requests: {cpu: 500m, memory: 2Gi}

runLauncher:
  type: K8sRunLauncher
  config:
    k8sRunLauncher:
      loadInclusterConfig: true
      imagePullPolicy: IfNotPresent
      envConfigMaps:
        - name: nutri-atlas-env
      envSecrets:
        - name: nutri-atlas-secrets
      volumes:
        - name: nutri-atlas-home
          persistentVolumeClaim:
            claimName: nutri-atlas-home
      volumeMounts:
        - name: nutri-atlas-home
          mountPath: /mnt/nutri-atlas
      runK8sConfig:
        containerConfig:                         # one HealthyFoodSubs split trains in ~5 GB on 2 cores
          resources:
            requests: {cpu: "2", memory: 12Gi}
            limits: {memory: 16Gi}
        jobSpecConfig:
          ttlSecondsAfterFinished: 86400
          backoffLimit: 0

dagsterDaemon:
  enabled: true
  runCoordinator:
    enabled: true
    type: QueuedRunCoordinator
    config:
      queuedRunCoordinator:
        maxConcurrentRuns: 4
  runMonitoring:
    enabled: true

telemetry:
  enabled: false
