# A sweep as a Kubernetes Indexed Job: each pod runs its shard of the plan
# (JOB_COMPLETION_INDEX, with --shards equal to completions) into a shared volume.
# Merge afterwards: servoscope sweep merge plan.json /work/parts/part_*.csv -o table.csv
apiVersion: batch/v1
kind: Job
metadata:
  name: servoscope-sweep
spec:
  completions: 8
  parallelism: 8
  completionMode: Indexed
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: servoscope:latest        # an image with the servoscope binary
          workingDir: /work
          command: ["sh", "-c"]
          args:
            - mkdir -p parts && servoscope sweep run plan.json --shards 8 -o parts/part_${JOB_COMPLETION_INDEX}.csv
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: servoscope-work    # holds plan.json, the model, the data, parts/
