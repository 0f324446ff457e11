# Nutri-ATLAS on Kubernetes: the shared project home, the environment every pod reads, and MLflow as a
# tracking server. Apply before the Helm release (helm/values.yaml):
#   kubectl -n nutri-atlas apply -f pipelines/deploy/mlflow.yaml
#
# * PersistentVolumeClaim nutri-atlas-home (ReadWriteMany: NFS, CephFS, EFS, Filestore...): the project home
#   (kb.duckdb, artifacts, reports, caches) under /mnt/nutri-atlas/home and the data directory under
#   /mnt/nutri-atlas/data, mounted at the same path by the code server, every run pod and MLflow. Fill the
#   data once: `kubectl cp ../shared/data POD:/mnt/nutri-atlas/data`, then run main_job (the build).
# * ConfigMap nutri-atlas-env: the variables the project reads (NUTRI_ATLAS_HOME, NUTRI_ATLAS_DATA_DIR,
#   MLFLOW_TRACKING_URI for pipelines/deploy/definitions.py's tracker, DAGSTER_COMPUTE_LOG_DIR).
# * MLflow: `mlflow server` with its run store in PostgreSQL (MLFLOW_BACKEND_STORE_URI from Secret
#   nutri-atlas-secrets, postgresql+psycopg2://USER:PASS@HOST:5432/mlflow) and its artifact store on the shared volume (--artifacts-destination, served through
#   the server). The asset runs' tracker creates its experiment with the artifact location
#   <home>/mlflow/artifacts, also on the shared volume, so run pods write artifacts there directly and the
#   server (same mount, same path) shows them. For an object store instead, point --artifacts-destination at
#   s3://BUCKET/mlflow with the AWS_* keys in nutri-atlas-secrets.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: nutri-atlas-home
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 100Gi
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: nutri-atlas-env
data:
  NUTRI_ATLAS_HOME: /mnt/nutri-atlas/home
  NUTRI_ATLAS_DATA_DIR: /mnt/nutri-atlas/data
  MLFLOW_TRACKING_URI: http://nutri-atlas-mlflow:5000
  DAGSTER_COMPUTE_LOG_DIR: /mnt/nutri-atlas/dagster/compute_logs
  HF_HUB_OFFLINE: "1"
  TRANSFORMERS_OFFLINE: "1"
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: nutri-atlas-mlflow
spec:
  replicas: 1
  selector:
    matchLabels: {app: nutri-atlas-mlflow}
  template:
    metadata:
      labels: {app: nutri-atlas-mlflow}
    spec:
      containers:
        - name: mlflow
          image: registry.example.org/nutri-atlas:0.1.0     # the project image (mlflow==3.18.0, psycopg2)
          command: ["mlflow", "server", "--host", "0.0.0.0", "--port", "5000",
                    "--backend-store-uri", "$(MLFLOW_BACKEND_STORE_URI)",
                    "--artifacts-destination", "/mnt/nutri-atlas/mlflow-artifacts", "--serve-artifacts"]
          envFrom:
            - secretRef: {name: nutri-atlas-secrets}
          ports:
            - containerPort: 5000
          volumeMounts:
            - name: nutri-atlas-home
              mountPath: /mnt/nutri-atlas
          resources:
            requests: {cpu: 250m, memory: 1Gi}
      volumes:
        - name: nutri-atlas-home
          persistentVolumeClaim:
            claimName: nutri-atlas-home
---
apiVersion: v1
kind: Service
metadata:
  name: nutri-atlas-mlflow
spec:
  selector: {app: nutri-atlas-mlflow}
  ports:
    - port: 5000
      targetPort: 5000
