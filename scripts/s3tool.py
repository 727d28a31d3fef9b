"""Small S3 client for scripts/it-scale.sh (boto3, from the moto venv), against the endpoint in
AWS_ENDPOINT. It is the test's independent view of the bucket: lanetrack writes with its own
client (object_store), this one reads what arrived.

  s3tool.py mkbucket BUCKET
  s3tool.py put FILE s3://BUCKET/KEY
  s3tool.py get s3://BUCKET/KEY FILE
  s3tool.py ls s3://BUCKET/PREFIX [--etag] one key a line (with its ETag), sorted
  s3tool.py ping                           exit 0 once the server answers
  s3tool.py rm s3://BUCKET/KEY
  s3tool.py check-conditional BUCKET       exit 0 only if a second If-None-Match put is refused
"""

import os
import sys

import boto3
import botocore


def client():
    return boto3.client(
        "s3",
        endpoint_url=os.environ["AWS_ENDPOINT"],
        aws_access_key_id=os.environ["AWS_ACCESS_KEY_ID"],
        aws_secret_access_key=os.environ["AWS_SECRET_ACCESS_KEY"],
        region_name=os.environ.get("AWS_REGION", "us-east-1"),
    )


def split(url):
    if not url.startswith("s3://"):
        sys.exit(f"s3tool: not an s3:// URL: {url}")
    bucket, _, key = url[len("s3://"):].partition("/")
    return bucket, key


def main(argv):
    s3 = client()
    cmd = argv[1] if len(argv) > 1 else ""
    if cmd == "mkbucket":
        s3.create_bucket(Bucket=argv[2])
    elif cmd == "put":
        b, k = split(argv[3])
        s3.upload_file(argv[2], b, k)
    elif cmd == "get":
        b, k = split(argv[2])
        s3.download_file(b, k, argv[3])
    elif cmd == "ls":
        b, k = split(argv[2])
        objects = []
        for page in s3.get_paginator("list_objects_v2").paginate(Bucket=b, Prefix=k):
            objects += page.get("Contents", [])
        for o in sorted(objects, key=lambda o: o["Key"]):
            print(f'{o["Key"]} {o["ETag"]}' if "--etag" in argv[3:] else o["Key"])
    elif cmd == "ping":
        s3.list_buckets()
    elif cmd == "rm":
        b, k = split(argv[2])
        s3.delete_object(Bucket=b, Key=k)
    elif cmd == "check-conditional":
        key = "conditional-put-check"
        s3.put_object(Bucket=argv[2], Key=key, Body=b"first", IfNoneMatch="*")
        try:
            s3.put_object(Bucket=argv[2], Key=key, Body=b"second", IfNoneMatch="*")
        except botocore.exceptions.ClientError as e:
            code = e.response["ResponseMetadata"]["HTTPStatusCode"]
            body = s3.get_object(Bucket=argv[2], Key=key)["Body"].read()
            s3.delete_object(Bucket=argv[2], Key=key)
            if code == 412 and body == b"first":
                return 0
            sys.exit(f"s3tool: second conditional put refused with {code}, object now {body!r}")
        sys.exit("s3tool: the server accepted a second If-None-Match: * put")
    else:
        sys.exit(__doc__)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
