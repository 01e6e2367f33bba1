# Sharded graph build, step 1 of 2: an Indexed Job whose pod I computes block I of 4 of
# the distance and transition stage (`mograph build --shard`, index from
# JOB_COMPLETION_INDEX, count from --shard-count, which must equal `completions`) and
# writes /data/parts/part-I.mgpart. Step 2 (build-merge-job.yaml) joins the parts; apply
# it once this Job is complete:
#   kubectl apply -f build-shards-job.yaml
#   kubectl wait --for=condition=complete job/mograph-build-shards --timeout=2h
#   kubectl apply -f build-merge-job.yaml
# To use more shards, change completions, parallelism and --shard-count together.
apiVersion: batch/v1
kind: Job
metadata:
  name: mograph-build-shards
  labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: build-shard}
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    metadata:
      labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: build-shard}
    spec:
      restartPolicy: OnFailure
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
        - name: build-shard
          image: mograph:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          args: [build, --bvh, /data/clips, --shard, env, --shard-count, "4",
                 --out, /data/parts/part-$(JOB_COMPLETION_INDEX).mgpart]
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: mograph-data}
