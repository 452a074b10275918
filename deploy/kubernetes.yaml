# cranedyn on Kubernetes against a managed PostgreSQL (docs/deploy.md):
#   kubectl create secret generic cranedyn-db \
#     --from-literal=url='postgresql://cranedyn:SECRET@db.example:5432/cranedyn?sslmode=require'
#   kubectl apply -f deploy/kubernetes.yaml -l component=service   # the replicas
#   kubectl create -f deploy/kubernetes.yaml -l component=workers  # a batch of workers
# The image is docker/Dockerfile's (its entrypoint: crane-server --bind
# 0.0.0.0 --port 8080 --static ...); `args` add to it. Every flag used here
# is checked against the binaries' --help by tests/integration/cli_test.py.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cranedyn
  labels: {app: cranedyn, component: service}
spec:
  replicas: 3
  selector:
    matchLabels: {app: cranedyn}
  template:
    metadata:
      labels: {app: cranedyn}
    spec:
      # SIGTERM: no new connections, every job this replica runs finishes
      # (each within --max-wall, 60 s); the queued ones stay in the shared
      # queue for the other replicas
      terminationGracePeriodSeconds: 90
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: crane-server
          image: registry.example/cranedyn:1
          args: ["--workers", "2", "--lease", "10", "--max-attempts", "3"]
          env:
            - name: CRANEDYN_DATABASE
              valueFrom:
                secretKeyRef: {name: cranedyn-db, key: url}
          ports:
            - {name: http, containerPort: 8080}
          # 200 while the process serves; "status": "degraded" (still 200)
          # while the database does not answer, so that a database outage
          # does not take every replica out of the Service at once
          readinessProbe:
            httpGet: {path: /api/v1/health, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /api/v1/health, port: http}
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          securityContext: {readOnlyRootFilesystem: true, allowPrivilegeEscalation: false}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: cranedyn
  labels: {app: cranedyn, component: service}
spec:
  selector: {app: cranedyn}
  ports:
    - {name: http, port: 80, targetPort: http}
---
# A batch of pure workers for a big study or backlog: each pod claims jobs
# from the shared queue and exits 0 once it is empty (--exit-when-idle),
# which completes its index.
apiVersion: batch/v1
kind: Job
metadata:
  name: cranedyn-workers
  labels: {app: cranedyn, component: workers}
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 16
  template:
    metadata:
      labels: {app: cranedyn-worker}
    spec:
      restartPolicy: OnFailure
      terminationGracePeriodSeconds: 90
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: worker
          image: registry.example/cranedyn:1
          command: ["cranesim", "worker", "--exit-when-idle", "-j", "2", "--lease", "10", "--max-attempts", "3"]
          env:
            - name: CRANEDYN_DATABASE
              valueFrom:
                secretKeyRef: {name: cranedyn-db, key: url}
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          securityContext: {readOnlyRootFilesystem: true, allowPrivilegeEscalation: false}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tmp
          emptyDir: {}
